//! `fields.vti`: a [`FieldSet`] as VTK XML ImageData (ParaView: File ▸ Open).
//!
//! One piece with `WholeExtent = "0 nx−1 0 ny−1 0 0"`, `Origin = "X0 Y0 0"` (node (0, 0)) and
//! `Spacing = "h h h"`; VTK's point order (X fastest) is the fields' row-major order. Every
//! field is a `Float64` point array, NaN outside its mask (ParaView shows NaN in its "NaN
//! colour" and thresholds ignore it); every mask is a `UInt8` point array (1 valid, 0 not),
//! e.g. `valid`. Arrays are inline `format="binary"`: base64 of one stream holding a UInt64
//! little-endian byte count and then the little-endian values, as VTK writes uncompressed
//! data (`header_type="UInt64"`, `byte_order="LittleEndian"`). Binary keeps NaN exact, which
//! VTK's ASCII reader does not parse. Settings are not written here (they are in
//! `fields.h5`). The file obeys the writing rules of [`crate::output`].

use super::{FieldSet, OutputError, write_bytes_atomically};
use rayon::prelude::*;
use std::fmt::Write;
use std::path::Path;

/// Writes `set` to `path` (normally `OUT/fields.vti`).
pub fn write_vti(set: &FieldSet, path: &Path) -> Result<(), OutputError> {
    set.check()?;
    let parts = vti_parts(set);
    write_bytes_atomically(path, &parts.iter().map(Vec::as_slice).collect::<Vec<_>>())
}

/// The XML text of the file, in parts to be written in order: the head, one per array (they
/// are encoded in parallel, base64 of megabytes) and the tail.
fn vti_parts(set: &FieldSet) -> Vec<Vec<u8>> {
    let g = set.grid;
    let extent = format!(
        "0 {} 0 {} 0 0",
        g.nx.saturating_sub(1),
        g.ny.saturating_sub(1)
    );
    let (x0, y0) = (g.i0 as f64 * g.h, g.j0 as f64 * g.h);
    let mut s = String::new();
    s.push_str("<?xml version=\"1.0\"?>\n");
    s.push_str(
        "<VTKFile type=\"ImageData\" version=\"1.0\" byte_order=\"LittleEndian\" \
         header_type=\"UInt64\">\n",
    );
    let _ = writeln!(
        s,
        "  <ImageData WholeExtent=\"{extent}\" Origin=\"{x0:?} {y0:?} 0\" Spacing=\"{h:?} {h:?} {h:?}\">",
        h = g.h
    );
    let _ = writeln!(s, "    <Piece Extent=\"{extent}\">");
    match set.fields.first() {
        Some(f) => {
            let _ = writeln!(s, "      <PointData Scalars=\"{}\">", f.name);
        }
        None => s.push_str("      <PointData>\n"),
    }
    let fields = set.fields.par_iter().map(|f| {
        let values = set.written_values(f);
        let bytes = values.iter().flat_map(|v| v.to_le_bytes());
        data_array("Float64", &f.name, 8 * values.len(), bytes)
    });
    let masks = set.masks.par_iter().map(|m| {
        let bytes = m.valid.iter().map(|&v| u8::from(v));
        data_array("UInt8", &m.name, m.valid.len(), bytes)
    });
    let tail = "      </PointData>\n      <CellData>\n      </CellData>\n    </Piece>\n  </ImageData>\n</VTKFile>\n";
    let mut parts = vec![s.into_bytes()];
    parts.par_extend(fields.chain(masks));
    parts.push(tail.as_bytes().to_vec());
    parts
}

/// One inline binary `DataArray` of the `len` little-endian bytes `data`.
fn data_array(ty: &str, name: &str, len: usize, data: impl Iterator<Item = u8>) -> Vec<u8> {
    let mut stream = Vec::with_capacity(8 + len);
    stream.extend_from_slice(&(len as u64).to_le_bytes());
    stream.extend(data);
    let head = format!(
        "        <DataArray type=\"{ty}\" Name=\"{name}\" NumberOfComponents=\"1\" \
         format=\"binary\">\n          "
    );
    let tail = b"\n        </DataArray>\n";
    let mut out = Vec::with_capacity(head.len() + stream.len().div_ceil(3) * 4 + tail.len());
    out.extend_from_slice(head.as_bytes());
    base64_into(&stream, &mut out);
    out.extend_from_slice(tail);
    out
}

/// Appends standard base64 (RFC 4648, with `=` padding) of `bytes` to `out`.
fn base64_into(bytes: &[u8], out: &mut Vec<u8>) {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let sextet = |n: u32, i: u32| ALPHABET[((n >> (18 - 6 * i)) & 63) as usize];
    let chunks = bytes.chunks_exact(3);
    let tail = chunks.remainder();
    for c in chunks {
        let n = (u32::from(c[0]) << 16) | (u32::from(c[1]) << 8) | u32::from(c[2]);
        out.extend_from_slice(&[sextet(n, 0), sextet(n, 1), sextet(n, 2), sextet(n, 3)]);
    }
    if !tail.is_empty() {
        let b1 = tail.get(1).copied().unwrap_or(0);
        let n = (u32::from(tail[0]) << 16) | (u32::from(b1) << 8);
        let third = if tail.len() == 2 { sextet(n, 2) } else { b'=' };
        out.extend_from_slice(&[sextet(n, 0), sextet(n, 1), third, b'=']);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_rfc_4648_test_vectors() {
        let cases = [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ];
        let base64 = |bytes: &[u8]| {
            let mut out = b"<".to_vec();
            base64_into(bytes, &mut out);
            String::from_utf8(out).unwrap()
        };
        for (plain, coded) in cases {
            assert_eq!(base64(plain.as_bytes()), format!("<{coded}"), "{plain:?}");
        }
        assert_eq!(base64(&[0xff, 0xfe, 0x00]), "<//4A");
    }
}
