//! `fields.h5`: a [`FieldSet`] as HDF5 (through the system libhdf5).
//!
//! Layout (every array row-major with shape (ny, nx): element `[iy, ix]` is the node at
//! X = X0 + ix·h, Y = Y0 + iy·h, the same order as the in-memory fields):
//!
//! | object | type | contents |
//! | --- | --- | --- |
//! | `/` attributes | | `X0`, `Y0` (node (0, 0)), `h` (float64); `i0`, `j0` (int64: X0 = i0·h, Y0 = j0·h); `nx`, `ny` (uint64); `layout` (text); `fields`, `masks` (text: the names, comma-separated, in order); `units` (`lj` or `si`, the scene's) and `units_note`; `program`, `version` (the writer, `espm-post` and its version); `command` (the command line, when known) |
//! | `/X`, `/Y` | float64 (nx), (ny) | the nodes' coordinates in the plough frame (1D: node `[iy, ix]` is at (`X[ix]`, `Y[iy]`); `numpy.meshgrid(f["X"], f["Y"])` gives the 2D arrays); attributes `units`, `quantity`; HDF5 dimension scales named `X` and `Y`, attached to dimension 1 and 0 of every field and mask, so that netCDF-4 readers (xarray with `engine="h5netcdf"`, `ncdump`) see the dimensions `(Y, X)` with these coordinates |
//! | `/<field>` | float64 (ny, nx) | the field, NaN outside its mask; attributes `mask` (the mask's name), `units` (the unit in the scene's system, [`Quantity::unit`]), `quantity` ([`Quantity::name`]) |
//! | `/masks/<mask>` | uint8 (ny, nx) | 1 where the mask holds, else 0; attribute `description` |
//! | `/settings` attributes | float64 or UTF-8 text | the run's settings |
//!
//! Vectors and tensors ([`super::Composite`]) are not written here: their components are.
//!
//! In Python: `f = h5py.File("fields.h5"); f["Dxx"][iy, ix]`, `f["X"][ix]`,
//! `f["Dxx"].attrs["units"]`, `f.attrs["h"]`, `f["settings"].attrs["spar"]`. The file obeys
//! the writing rules of [`crate::output`].

use super::quantity::{UNITS_NOTE, parse_system, system_name};
use super::{Attr, Field, FieldSet, Mask, OutputError, Quantity};
use crate::grid::Grid;
use hdf5_metno as hdf5;
use hdf5_metno::types::{TypeDescriptor, VarLenUnicode};
use std::path::Path;

/// Text of the root attribute `layout`.
pub const LAYOUT: &str = "row-major (ny, nx): [iy, ix] is the node at X = X0 + ix*h, Y = Y0 + iy*h";

/// Writes `set` to `path` (normally `OUT/fields.h5`), through
/// [`crate::util::fs::write_with`]: libhdf5 creates the file in a fresh private directory, and
/// only a file whose every HDF5 call, flush and close succeeded is synced and renamed over
/// `path`.
pub fn write_h5(set: &FieldSet, path: &Path) -> Result<(), OutputError> {
    set.check()?;
    crate::util::fs::write_with(path, |tmp| {
        write_file(set, tmp).map_err(|source| OutputError::Hdf5 {
            path: path.to_path_buf(),
            source,
        })
    })
}

/// Writes `set` to `path`, which must not exist: a file of an output set's private stage
/// ([`crate::util::fs::OutputSet::path`]), synced with the set at its commit.
pub fn write_h5_new(set: &FieldSet, path: &Path) -> Result<(), OutputError> {
    set.check()?;
    write_file(set, path).map_err(|source| OutputError::Hdf5 {
        path: path.to_path_buf(),
        source,
    })
}

/// Creates `path` (exclusively) and writes `set` into it. Every object is closed before the
/// file is flushed and closed, each with its error checked: libhdf5 defers writes to the
/// flush, and a file closed while an object is still open is only closed (and flushed) when
/// that object is dropped, where an error (a full disk) would be lost.
fn write_file(set: &FieldSet, path: &Path) -> hdf5::Result<()> {
    let file = hdf5::File::create_excl(path)?;
    write_contents(&file, set)?;
    file.flush()?;
    file.close()
}

/// The grid, fields, masks and settings; every object made here is closed on return.
fn write_contents(file: &hdf5::File, set: &FieldSet) -> hdf5::Result<()> {
    write_grid(file, &set.grid)?;
    let names = |v: Vec<&str>| v.join(",");
    write_text(file, "layout", LAYOUT)?;
    write_text(file, "program", "espm-post")?;
    write_text(file, "version", env!("CARGO_PKG_VERSION"))?;
    write_text(file, "units", system_name(set.units))?;
    write_text(file, "units_note", UNITS_NOTE)?;
    if let Some(c) = &set.command {
        write_text(file, "command", c)?;
    }
    let (x, y) = write_coordinates(file, set)?;
    write_text(file, "fields", &names(set.field_names()))?;
    write_text(
        file,
        "masks",
        &names(set.masks.iter().map(|m| m.name.as_str()).collect()),
    )?;
    let shape = (set.grid.ny, set.grid.nx);
    let mut values = Vec::new();
    for field in &set.fields {
        let ds = file
            .new_dataset::<f64>()
            .shape(shape)
            .create(field.name.as_str())?;
        set.written_values_into(field, &mut values);
        ds.write_raw(&values)?;
        attach_scales(&ds, &x, &y)?;
        write_text(&ds, "mask", &field.mask)?;
        write_quantity(&ds, field.quantity, set)?;
    }
    let masks = file.create_group("masks")?;
    let mut bytes = Vec::new();
    for mask in &set.masks {
        bytes.clear();
        bytes.extend(mask.valid.iter().map(|&v| u8::from(v)));
        let ds = masks
            .new_dataset::<u8>()
            .shape(shape)
            .create(mask.name.as_str())?;
        ds.write_raw(&bytes)?;
        attach_scales(&ds, &x, &y)?;
        write_text(&ds, "description", &mask.description)?;
    }
    let settings = file.create_group("settings")?;
    for (name, value) in &set.attrs {
        match value {
            Attr::Number(x) => write_number(&settings, name, *x)?,
            Attr::Text(s) => write_text(&settings, name, s)?,
        }
    }
    Ok(())
}

/// `/X` and `/Y`: the nodes' coordinates along each axis, made dimension scales of those
/// names; returned as (X, Y).
fn write_coordinates(
    file: &hdf5::File,
    set: &FieldSet,
) -> hdf5::Result<(hdf5::Dataset, hdf5::Dataset)> {
    let g = set.grid;
    let axis = |name: &str, values: Vec<f64>| -> hdf5::Result<hdf5::Dataset> {
        let ds = file.new_dataset::<f64>().shape(values.len()).create(name)?;
        ds.write_raw(&values)?;
        write_quantity(&ds, Quantity::Length, set)?;
        scales::set_scale(&ds, name)?;
        Ok(ds)
    };
    Ok((
        axis("X", (0..g.nx).map(|ix| g.x(ix)).collect())?,
        axis("Y", (0..g.ny).map(|iy| g.y(iy)).collect())?,
    ))
}

/// Attaches the scales `y` and `x` to dimensions 0 and 1 of the (ny, nx) dataset `ds`.
fn attach_scales(ds: &hdf5::Dataset, x: &hdf5::Dataset, y: &hdf5::Dataset) -> hdf5::Result<()> {
    scales::attach(ds, y, 0)?;
    scales::attach(ds, x, 1)
}

/// HDF5 dimension scales (libhdf5_hl's `H5DS` interface, which the `hdf5-metno` binding does
/// not wrap): the two calls this file needs, each under the binding's library lock, with its
/// error turned into the binding's.
mod scales {
    use hdf5_metno as hdf5;
    use hdf5_metno_sys::h5::herr_t;
    use hdf5_metno_sys::h5i::hid_t;
    use std::ffi::{CString, c_char, c_uint};

    unsafe extern "C" {
        fn H5DSset_scale(dsid: hid_t, dimname: *const c_char) -> herr_t;
        fn H5DSattach_scale(did: hid_t, dsid: hid_t, idx: c_uint) -> herr_t;
    }

    /// Makes `ds` a dimension scale named `name`.
    pub fn set_scale(ds: &hdf5::Dataset, name: &str) -> hdf5::Result<()> {
        let name = CString::new(name).map_err(|e| hdf5::Error::from(e.to_string()))?;
        // SAFETY: `ds` is an open dataset for the call's length and `name` a NUL-terminated
        // string that outlives it; the lock serialises the call with the binding's own.
        check(hdf5::sync::sync(|| unsafe {
            H5DSset_scale(ds.id(), name.as_ptr())
        }))
    }

    /// Attaches the scale `scale` to dimension `dim` of `ds`.
    pub fn attach(ds: &hdf5::Dataset, scale: &hdf5::Dataset, dim: u32) -> hdf5::Result<()> {
        // SAFETY: both are open datasets for the call's length; the lock as above.
        check(hdf5::sync::sync(|| unsafe {
            H5DSattach_scale(ds.id(), scale.id(), dim)
        }))
    }

    /// An `H5DS` call's status: negative is an error (libhdf5 keeps its stack).
    fn check(status: herr_t) -> hdf5::Result<()> {
        if status < 0 {
            Err(hdf5::Error::from("an HDF5 dimension-scale call failed"))
        } else {
            Ok(())
        }
    }
}

/// The attributes `units` and `quantity` of a dataset of `quantity`.
fn write_quantity(ds: &hdf5::Dataset, quantity: Quantity, set: &FieldSet) -> hdf5::Result<()> {
    write_text(ds, "units", quantity.unit(set.units))?;
    write_text(ds, "quantity", quantity.name())
}

fn write_grid(file: &hdf5::File, g: &Grid) -> hdf5::Result<()> {
    write_number(file, "X0", g.i0 as f64 * g.h)?;
    write_number(file, "Y0", g.j0 as f64 * g.h)?;
    write_number(file, "h", g.h)?;
    file.new_attr::<i64>().create("i0")?.write_scalar(&g.i0)?;
    file.new_attr::<i64>().create("j0")?.write_scalar(&g.j0)?;
    file.new_attr::<u64>()
        .create("nx")?
        .write_scalar(&(g.nx as u64))?;
    file.new_attr::<u64>()
        .create("ny")?
        .write_scalar(&(g.ny as u64))
}

fn write_number(loc: &hdf5::Location, name: &str, x: f64) -> hdf5::Result<()> {
    loc.new_attr::<f64>().create(name)?.write_scalar(&x)
}

fn write_text(loc: &hdf5::Location, name: &str, s: &str) -> hdf5::Result<()> {
    let s: VarLenUnicode = s
        .parse()
        .map_err(|e| hdf5::Error::from(format!("attribute `{name}`: {e}")))?;
    loc.new_attr::<VarLenUnicode>()
        .create(name)?
        .write_scalar(&s)
}

/// Reads a `fields.h5` written by [`write_h5`] back into a [`FieldSet`].
pub fn read_h5(path: &Path) -> Result<FieldSet, OutputError> {
    let hdf5_err = |source| OutputError::Hdf5 {
        path: path.to_path_buf(),
        source,
    };
    let file = hdf5::File::open(path).map_err(hdf5_err)?;
    if !file
        .attr_names()
        .map_err(hdf5_err)?
        .iter()
        .any(|n| n == "fields")
    {
        return Err(OutputError::Format {
            path: path.to_path_buf(),
            message: "not a field file of espm (no root attribute `fields`)".to_string(),
        });
    }
    let grid = read_grid(&file).map_err(hdf5_err)?;
    let format = |message: String| OutputError::Format {
        path: path.to_path_buf(),
        message,
    };
    let units = read_text(&file, "units").map_err(|e| format(older(e)))?;
    let units = parse_system(&units)
        .ok_or_else(|| format(format!("root attribute `units` = {units:?}, not lj or si")))?;
    let mut set = FieldSet::new(grid, units);
    let masks = file.group("masks").map_err(hdf5_err)?;
    for name in list(&read_text(&file, "masks").map_err(hdf5_err)?) {
        let bytes = read_array::<u8>(&masks, name, grid).map_err(hdf5_err)?;
        let ds = masks.dataset(name).map_err(hdf5_err)?;
        set.masks.push(Mask {
            name: name.to_string(),
            description: read_text(&ds, "description").map_err(|e| format(older(e)))?,
            valid: mask_bits(&bytes, name, path)?,
        });
    }
    for name in list(&read_text(&file, "fields").map_err(hdf5_err)?) {
        let values = read_array::<f64>(&file, name, grid).map_err(hdf5_err)?;
        let ds = file.dataset(name).map_err(hdf5_err)?;
        let mask = read_text(&ds, "mask").map_err(hdf5_err)?;
        let quantity = read_text(&ds, "quantity").map_err(|e| format(older(e)))?;
        let quantity = Quantity::parse(&quantity).ok_or_else(|| {
            format(format!(
                "dataset `{name}`: attribute `quantity` = {quantity:?} names no quantity"
            ))
        })?;
        set.fields.push(Field {
            name: name.to_string(),
            values,
            mask,
            quantity,
        });
    }
    let settings = file.group("settings").map_err(hdf5_err)?;
    set.attrs = read_settings(&settings).map_err(hdf5_err)?;
    if file
        .attr_names()
        .map_err(hdf5_err)?
        .iter()
        .any(|n| n == "command")
    {
        set.command = Some(read_text(&file, "command").map_err(hdf5_err)?);
    }
    Ok(set)
}

/// A missing attribute's error, saying that the file may be older than the attributes.
fn older(e: hdf5::Error) -> String {
    format!(
        "{e} (fields.h5 written by an espm-post before units and mask descriptions were \
         written: run it again)"
    )
}

/// The names of a comma-separated list (none for an empty text).
fn list(s: &str) -> impl Iterator<Item = &str> {
    s.split(',').filter(|n| !n.is_empty())
}

fn read_grid(file: &hdf5::File) -> hdf5::Result<Grid> {
    let size = |name: &str| -> hdf5::Result<usize> {
        let n: u64 = file.attr(name)?.read_scalar()?;
        usize::try_from(n).map_err(|_| hdf5::Error::from(format!("attribute `{name}` = {n}")))
    };
    Ok(Grid {
        h: file.attr("h")?.read_scalar()?,
        i0: file.attr("i0")?.read_scalar()?,
        j0: file.attr("j0")?.read_scalar()?,
        nx: size("nx")?,
        ny: size("ny")?,
    })
}

fn read_text(loc: &hdf5::Location, name: &str) -> hdf5::Result<String> {
    let s: VarLenUnicode = loc.attr(name)?.read_scalar()?;
    Ok(s.as_str().to_string())
}

/// A dataset of `group` that must have the grid's shape (ny, nx).
fn read_array<T: hdf5::H5Type>(group: &hdf5::Group, name: &str, g: Grid) -> hdf5::Result<Vec<T>> {
    let ds = group.dataset(name)?;
    let shape = ds.shape();
    if shape != [g.ny, g.nx] {
        return Err(format!(
            "dataset `{name}` has shape {shape:?}, the grid is ({}, {})",
            g.ny, g.nx
        )
        .into());
    }
    ds.read_raw()
}

fn mask_bits(bytes: &[u8], name: &str, path: &Path) -> Result<Vec<bool>, OutputError> {
    bytes
        .iter()
        .map(|&b| match b {
            0 => Ok(false),
            1 => Ok(true),
            _ => Err(OutputError::Format {
                path: path.to_path_buf(),
                message: format!("mask `{name}` holds {b}, not 0 or 1"),
            }),
        })
        .collect()
}

fn read_settings(group: &hdf5::Group) -> hdf5::Result<Vec<(String, Attr)>> {
    group
        .attr_names()?
        .into_iter()
        .map(|name| {
            let attr = group.attr(&name)?;
            let value = match attr.dtype()?.to_descriptor()? {
                TypeDescriptor::Float(_) => Attr::Number(attr.read_scalar()?),
                TypeDescriptor::VarLenUnicode => {
                    Attr::Text(attr.read_scalar::<VarLenUnicode>()?.as_str().to_string())
                }
                other => {
                    return Err(
                        format!("setting `{name}` has type {other}, not float64 or text").into(),
                    );
                }
            };
            Ok((name, value))
        })
        .collect()
}
