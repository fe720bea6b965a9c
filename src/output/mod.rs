//! Node fields on the grid written for ParaView, Python and spreadsheets (docs/METHOD.md §5).
//!
//! Input: a [`FieldSet`]: the grid, named node fields (row-major, `index = iy * nx + ix`, see
//! [`Grid`]) each with its [`Quantity`], named and described masks that say where each field
//! is defined, vectors and tensors made of fields, the scene's unit system and the run's
//! settings as key/value attributes. Outputs:
//! - [`h5`]: `fields.h5` (HDF5), one dataset of shape (ny, nx) per field, with its unit;
//! - [`vti`]: `fields.vti` (VTK XML ImageData), one point array per field, vector, tensor and
//!   mask;
//! - [`vtp`]: polylines as VTK XML PolyData (the plough's face and the free surface);
//! - [`profile`]: `profile_y{Y}.csv`, every field along one row of constant Y;
//! - [`compare`]: e_rel (eq. 4.5) between field files.
//!
//! Rules every writer keeps:
//! - **Nothing half-written, nothing through a link.** A file is written by
//!   [`crate::util::fs::write_atomic`] or [`crate::util::fs::write_with`] (libhdf5): a fresh
//!   temporary file, every write and its `fsync` checked, then renamed over the target; on any
//!   error the temporary file is removed and an earlier file of the target's name is left as
//!   it was. A target that is a symlink, directory or device node is refused. Write into an
//!   [`crate::util::fs::OutputSet`] to replace a run's files as one set.
//! - **No silent non-finite numbers.** NaN is written only to mark a node outside a field's
//!   mask, and every such node is written as NaN. A NaN or ±∞ inside the mask, ±∞ anywhere, or
//!   a non-finite numeric attribute is an error naming the field and node; nothing is written.
//!
//! Units are the scene's (lengths for the grid, the fields' own units for their values).

pub mod compare;
pub mod h5;
pub mod profile;
pub mod quantity;
pub mod vti;
pub mod vtp;

use crate::grid::Grid;
use crate::kinematics::Kinematics;
use crate::scene::Units;
pub use quantity::Quantity;
use std::path::PathBuf;

/// Names a field or mask may not take: `fields.h5` holds these objects beside the fields.
pub const RESERVED: [&str; 4] = ["X", "Y", "masks", "settings"];

/// A field file's contents: node fields, their masks, and settings.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldSet {
    pub grid: Grid,
    /// The scene's unit system, in which every field's [`Quantity`] has its unit.
    pub units: Units,
    pub fields: Vec<Field>,
    pub masks: Vec<Mask>,
    /// Vectors and tensors made of fields (written as such in `fields.vti`).
    pub composites: Vec<Composite>,
    /// The run's settings, written as attributes (in `fields.h5`).
    pub attrs: Vec<(String, Attr)>,
    /// The command line that wrote the set (`fields.h5`'s root attribute `command`).
    pub command: Option<String>,
}

/// One node field.
#[derive(Debug, Clone, PartialEq)]
pub struct Field {
    pub name: String,
    /// One value per node, row-major.
    pub values: Vec<f64>,
    /// Name of the mask (in [`FieldSet::masks`]) of the nodes where the field is defined.
    pub mask: String,
    pub quantity: Quantity,
}

/// Nodes where something is defined (`true`).
#[derive(Debug, Clone, PartialEq)]
pub struct Mask {
    pub name: String,
    /// What the mask selects, in words (the `description` attribute in `fields.h5`).
    pub description: String,
    pub valid: Vec<bool>,
}

/// A vector or a symmetric tensor of the plane, made of scalar fields of the set.
#[derive(Debug, Clone, PartialEq)]
pub struct Composite {
    pub name: String,
    pub kind: CompositeKind,
    /// The fields of its components: (x, y) of a vector, (xx, xy, yy) of a tensor. They share
    /// one mask.
    pub components: Vec<String>,
}

/// How a [`Composite`]'s components make it up.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CompositeKind {
    /// (x, y): a vector of the plane.
    Vector,
    /// (xx, xy, yy): a symmetric tensor of the plane.
    Tensor,
}

impl CompositeKind {
    /// How many components make it up.
    pub fn components(self) -> usize {
        match self {
            CompositeKind::Vector => 2,
            CompositeKind::Tensor => 3,
        }
    }
}

/// A setting's value.
#[derive(Debug, Clone, PartialEq)]
pub enum Attr {
    Text(String),
    Number(f64),
}

impl From<&str> for Attr {
    fn from(s: &str) -> Attr {
        Attr::Text(s.to_string())
    }
}

impl From<String> for Attr {
    fn from(s: String) -> Attr {
        Attr::Text(s)
    }
}

impl From<f64> for Attr {
    fn from(x: f64) -> Attr {
        Attr::Number(x)
    }
}

/// What went wrong writing or reading a field file, and where.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: HDF5: {source}")]
    Hdf5 {
        path: PathBuf,
        source: hdf5_metno::Error,
    },
    #[error("{path}: {message}")]
    Format { path: PathBuf, message: String },
    #[error(transparent)]
    Fs(#[from] crate::util::fs::FsError),
    #[error(
        "field `{field}` at node ({ix}, {iy}), (X, Y) = ({x}, {y}): {value} is not a finite \
         number{context}"
    )]
    NonFinite {
        field: String,
        ix: usize,
        iy: usize,
        x: f64,
        y: f64,
        value: f64,
        /// Why the value may not be NaN there.
        context: String,
    },
    #[error("`{name}` has {found} values, the grid has {expected} nodes")]
    Length {
        name: String,
        found: usize,
        expected: usize,
    },
    #[error("the name `{0}` is used twice")]
    Duplicate(String),
    #[error("the name `{0:?}` is not allowed: use letters, digits, `_`, `.` and `-`")]
    BadName(String),
    #[error("field `{field}` names mask `{mask}`, which the set does not hold")]
    UnknownMask { field: String, mask: String },
    #[error("the name `{0}` is reserved for the coordinates, masks or settings")]
    Reserved(String),
    #[error("{kind:?} `{name}`: {message}")]
    BadComposite {
        name: String,
        kind: CompositeKind,
        message: String,
    },
    #[error("attribute `{name}`: {message}")]
    BadAttr { name: String, message: String },
    #[error("no field `{field}` in the set (it holds: {present})")]
    UnknownField { field: String, present: String },
    #[error("the grid has no nodes ({nx} × {ny})")]
    EmptyGrid { nx: usize, ny: usize },
    #[error("no grid row at Y = {y} (rows from Y = {first} to {last})")]
    RowOffGrid { y: f64, first: f64, last: f64 },
}

impl FieldSet {
    /// An empty set on `grid`, in the scene units `units`.
    pub fn new(grid: Grid, units: Units) -> FieldSet {
        FieldSet {
            grid,
            units,
            fields: Vec::new(),
            masks: Vec::new(),
            composites: Vec::new(),
            attrs: Vec::new(),
            command: None,
        }
    }

    /// Records the command line that wrote the set.
    pub fn with_command(mut self, command: &str) -> FieldSet {
        self.command = Some(command.to_string());
        self
    }

    /// Adds a mask that selects what `description` says.
    pub fn with_mask(mut self, name: &str, description: &str, valid: Vec<bool>) -> FieldSet {
        self.masks.push(Mask {
            name: name.to_string(),
            description: description.to_string(),
            valid,
        });
        self
    }

    /// Adds a field of `quantity` defined where mask `mask` is true.
    pub fn with_field(
        mut self,
        name: &str,
        quantity: Quantity,
        values: Vec<f64>,
        mask: &str,
    ) -> FieldSet {
        self.fields.push(Field {
            name: name.to_string(),
            values,
            mask: mask.to_string(),
            quantity,
        });
        self
    }

    /// Adds the vector `name` with components the fields `x`, `y`.
    pub fn with_vector(self, name: &str, [x, y]: [&str; 2]) -> FieldSet {
        self.with_composite(name, CompositeKind::Vector, &[x, y])
    }

    /// Adds the symmetric tensor `name` with components the fields `xx`, `xy`, `yy`.
    pub fn with_tensor(self, name: &str, [xx, xy, yy]: [&str; 3]) -> FieldSet {
        self.with_composite(name, CompositeKind::Tensor, &[xx, xy, yy])
    }

    fn with_composite(mut self, name: &str, kind: CompositeKind, parts: &[&str]) -> FieldSet {
        self.composites.push(Composite {
            name: name.to_string(),
            kind,
            components: parts.iter().map(|p| p.to_string()).collect(),
        });
        self
    }

    /// Adds a setting.
    pub fn with_attr(mut self, name: &str, value: impl Into<Attr>) -> FieldSet {
        self.attrs.push((name.to_string(), value.into()));
        self
    }

    /// The field called `name`.
    pub fn field(&self, name: &str) -> Result<&Field, OutputError> {
        self.fields
            .iter()
            .find(|f| f.name == name)
            .ok_or_else(|| OutputError::UnknownField {
                field: name.to_string(),
                present: self.field_names().join(", "),
            })
    }

    /// The mask called `name`.
    pub fn mask(&self, name: &str) -> Option<&Mask> {
        self.masks.iter().find(|m| m.name == name)
    }

    /// Names of the fields, in order.
    pub fn field_names(&self) -> Vec<&str> {
        self.fields.iter().map(|f| f.name.as_str()).collect()
    }

    /// The values of `field` as written: NaN wherever its mask is false.
    pub fn written_values(&self, field: &Field) -> Vec<f64> {
        let mut values = Vec::new();
        self.written_values_into(field, &mut values);
        values
    }

    /// [`written_values`](Self::written_values) into `out` (cleared first), so that one
    /// buffer serves every field of a writer.
    pub fn written_values_into(&self, field: &Field, out: &mut Vec<f64>) {
        out.clear();
        match self.mask(&field.mask) {
            Some(m) => out.extend(
                field
                    .values
                    .iter()
                    .zip(&m.valid)
                    .map(|(&v, &valid)| if valid { v } else { f64::NAN }),
            ),
            None => out.resize(field.values.len(), f64::NAN),
        }
    }

    /// Checks the set against the rules of the module documentation: a grid with nodes, names
    /// unique, plain and not [`RESERVED`], lengths equal to the grid's, masks present, values
    /// finite inside their masks, no ±∞, composites made of fields that share a mask, numeric
    /// attributes finite and text attributes free of NUL.
    pub fn check(&self) -> Result<(), OutputError> {
        if self.grid.is_empty() {
            return Err(OutputError::EmptyGrid {
                nx: self.grid.nx,
                ny: self.grid.ny,
            });
        }
        self.check_names()?;
        for m in &self.masks {
            self.check_len(&m.name, m.valid.len())?;
        }
        for f in &self.fields {
            self.check_len(&f.name, f.values.len())?;
            let mask = self.mask(&f.mask).ok_or_else(|| OutputError::UnknownMask {
                field: f.name.clone(),
                mask: f.mask.clone(),
            })?;
            self.check_values(f, mask)?;
        }
        self.composites
            .iter()
            .try_for_each(|c| self.check_composite(c))?;
        self.attrs
            .iter()
            .try_for_each(|(name, value)| check_attr(name, value))
    }

    fn check_names(&self) -> Result<(), OutputError> {
        let mut seen = std::collections::HashSet::new();
        let names = self.fields.iter().map(|f| &f.name);
        let names = names.chain(self.masks.iter().map(|m| &m.name));
        let names = names.chain(self.composites.iter().map(|c| &c.name));
        for name in names {
            check_name(name)?;
            if RESERVED.contains(&name.as_str()) {
                return Err(OutputError::Reserved(name.clone()));
            }
            if !seen.insert(name) {
                return Err(OutputError::Duplicate(name.clone()));
            }
        }
        let mut seen = std::collections::HashSet::new();
        for (name, _) in &self.attrs {
            check_name(name)?;
            if !seen.insert(name) {
                return Err(OutputError::Duplicate(name.clone()));
            }
        }
        Ok(())
    }

    /// The components of `c` are fields of the set, as many as its kind has, on one mask.
    fn check_composite(&self, c: &Composite) -> Result<(), OutputError> {
        let bad = |message: String| OutputError::BadComposite {
            name: c.name.clone(),
            kind: c.kind,
            message,
        };
        if c.components.len() != c.kind.components() {
            return Err(bad(format!(
                "{} components, it needs {}",
                c.components.len(),
                c.kind.components()
            )));
        }
        let fields = c
            .components
            .iter()
            .map(|n| self.field(n))
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| bad(e.to_string()))?;
        match fields.iter().find(|f| f.mask != fields[0].mask) {
            Some(f) => Err(bad(format!(
                "its components lie on different masks (`{}` on `{}`, `{}` on `{}`)",
                fields[0].name, fields[0].mask, f.name, f.mask
            ))),
            None => Ok(()),
        }
    }

    fn check_len(&self, name: &str, found: usize) -> Result<(), OutputError> {
        if found == self.grid.len() {
            Ok(())
        } else {
            Err(OutputError::Length {
                name: name.to_string(),
                found,
                expected: self.grid.len(),
            })
        }
    }

    fn check_values(&self, f: &Field, mask: &Mask) -> Result<(), OutputError> {
        let bad = f
            .values
            .iter()
            .zip(&mask.valid)
            .position(|(v, &valid)| v.is_infinite() || (valid && v.is_nan()));
        let Some(k) = bad else {
            return Ok(());
        };
        let value = f.values[k];
        let (ix, iy) = self.grid.coords(k);
        let context = if mask.valid[k] {
            format!(" inside its mask `{}`", mask.name)
        } else {
            String::new()
        };
        Err(OutputError::NonFinite {
            field: f.name.clone(),
            ix,
            iy,
            x: self.grid.x(ix),
            y: self.grid.y(iy),
            value,
            context,
        })
    }
}

/// Names are plain so that they are valid HDF5 link names, XML attribute values and CSV
/// headers without quoting.
fn check_name(name: &str) -> Result<(), OutputError> {
    let plain = |c: char| c.is_ascii_alphanumeric() || matches!(c, '_' | '.' | '-');
    if !name.is_empty() && name != "." && name != ".." && name.chars().all(plain) {
        Ok(())
    } else {
        Err(OutputError::BadName(name.to_string()))
    }
}

fn check_attr(name: &str, value: &Attr) -> Result<(), OutputError> {
    let message = match value {
        Attr::Number(x) if !x.is_finite() => format!("{x} is not a finite number"),
        Attr::Text(s) if s.contains('\0') => "text holds a NUL character".to_string(),
        _ => return Ok(()),
    };
    Err(OutputError::BadAttr {
        name: name.to_string(),
        message,
    })
}

/// What the mask `valid` of [`FieldSet::kinematics`] selects.
pub const VALID: &str = "nodes with grains in the window, ahead of the face (or at or below the \
     tip's row), with a neighbour along each axis: where V, L, D and a are defined";

impl FieldSet {
    /// The kinematics fields (`vx, vy, Lxx, Lxy, Lyx, Lyy, Dxx, Dxy, Dyy, Dnorm, dilatation,
    /// spin, Dnn, Dtt, Dnt, ax, ay`) on the mask `valid`, the vectors `V` (vx, vy) and `a`
    /// (ax, ay) and the tensor `D` (Dxx, Dxy, Dyy), with the window's time as `t`, in the
    /// scene units `units`.
    pub fn kinematics(k: &Kinematics, units: Units) -> FieldSet {
        use Quantity::{Acceleration, Rate, Velocity};
        let fields = [
            ("vx", Velocity, &k.vx),
            ("vy", Velocity, &k.vy),
            ("Lxx", Rate, &k.lxx),
            ("Lxy", Rate, &k.lxy),
            ("Lyx", Rate, &k.lyx),
            ("Lyy", Rate, &k.lyy),
            ("Dxx", Rate, &k.dxx),
            ("Dxy", Rate, &k.dxy),
            ("Dyy", Rate, &k.dyy),
            ("Dnorm", Rate, &k.dnorm),
            ("dilatation", Rate, &k.dilatation),
            ("spin", Rate, &k.spin),
            ("Dnn", Rate, &k.dnn),
            ("Dtt", Rate, &k.dtt),
            ("Dnt", Rate, &k.dnt),
            ("ax", Acceleration, &k.ax),
            ("ay", Acceleration, &k.ay),
        ];
        let set = FieldSet::new(k.grid, units)
            .with_mask("valid", VALID, k.valid.clone())
            .with_attr("t", k.t);
        fields
            .into_iter()
            .fold(set, |set, (name, quantity, values)| {
                set.with_field(name, quantity, values.clone(), "valid")
            })
            .with_vector("V", ["vx", "vy"])
            .with_vector("a", ["ax", "ay"])
            .with_tensor("D", ["Dxx", "Dxy", "Dyy"])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn set() -> FieldSet {
        let grid = Grid {
            h: 0.5,
            i0: -1,
            j0: 0,
            nx: 3,
            ny: 2,
        };
        FieldSet::new(grid, Units::Lj)
            .with_mask("valid", "test", vec![true, true, false, true, true, true])
            .with_field(
                "p",
                Quantity::Stress,
                vec![1.0, 2.0, f64::NAN, 4.0, 5.0, 6.0],
                "valid",
            )
    }

    /// [`FieldSet::check`] of the test set with one more field: `name`, `n` zeros on `mask`.
    fn check_with(name: &str, q: Quantity, n: usize, mask: &str) -> Result<(), OutputError> {
        set().with_field(name, q, vec![0.0; n], mask).check()
    }

    #[test]
    fn nan_is_allowed_only_outside_the_mask() {
        assert!(set().check().is_ok());
        let mut s = set();
        s.fields[0].values[1] = f64::NAN;
        let e = s.check().unwrap_err();
        assert!(e.to_string().contains("node (1, 0)"), "{e}");
        assert!(e.to_string().contains("inside its mask `valid`"), "{e}");
        let mut s = set();
        s.fields[0].values[2] = f64::NEG_INFINITY;
        assert!(matches!(
            s.check(),
            Err(OutputError::NonFinite { ix: 2, iy: 0, .. })
        ));
    }

    #[test]
    fn masked_nodes_are_written_as_nan() {
        let mut s = set();
        s.fields[0].values[2] = 7.0;
        let w = s.written_values(&s.fields[0]);
        assert!(w[2].is_nan());
        assert_eq!(w[3], 4.0);
    }

    #[test]
    fn names_lengths_masks_and_attributes_are_checked() {
        let e = check_with("p", Quantity::Stress, 6, "valid");
        assert!(matches!(e, Err(OutputError::Duplicate(n)) if n == "p"));
        let e = set().with_mask("p", "", vec![true; 6]).check();
        assert!(matches!(e, Err(OutputError::Duplicate(n)) if n == "p"));
        let e = check_with("a/b", Quantity::Stress, 6, "valid");
        assert!(matches!(e, Err(OutputError::BadName(_))));
        let e = check_with("q", Quantity::Stress, 5, "valid");
        assert!(matches!(e, Err(OutputError::Length { found: 5, .. })));
        let e = check_with("q", Quantity::Stress, 6, "yield");
        assert!(matches!(e, Err(OutputError::UnknownMask { .. })));
        let e = set().with_attr("beta", f64::INFINITY).check();
        assert!(matches!(e, Err(OutputError::BadAttr { .. })));
        let e = set().with_attr("x", "a\0b").check();
        assert!(matches!(e, Err(OutputError::BadAttr { .. })));
        let mut s = set();
        s.grid.ny = 0;
        assert!(matches!(
            s.check(),
            Err(OutputError::EmptyGrid { nx: 3, ny: 0 })
        ));
    }

    #[test]
    fn reserved_names_and_bad_composites_are_refused() {
        let e = check_with("X", Quantity::Length, 6, "valid");
        assert!(matches!(e, Err(OutputError::Reserved(n)) if n == "X"));
        let e = set().with_mask("masks", "", vec![true; 6]).check();
        assert!(matches!(e, Err(OutputError::Reserved(_))));
        let two = || {
            set()
                .with_mask("other", "", vec![true; 6])
                .with_field("q", Quantity::Stress, vec![0.0; 6], "other")
                .with_field("r", Quantity::Stress, vec![0.0; 6], "valid")
        };
        assert!(two().with_vector("v", ["p", "r"]).check().is_ok());
        let e = two().with_vector("v", ["p", "q"]).check().unwrap_err();
        assert!(e.to_string().contains("different masks"), "{e}");
        let e = two()
            .with_tensor("s", ["p", "r", "nope"])
            .check()
            .unwrap_err();
        assert!(e.to_string().contains("no field `nope`"), "{e}");
        let e = two().with_vector("p", ["p", "r"]).check().unwrap_err();
        assert!(matches!(e, OutputError::Duplicate(n) if n == "p"));
    }
}
