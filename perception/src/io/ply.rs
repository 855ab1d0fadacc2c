//! PLY files (ascii and binary little-endian): the x, y, z of the `vertex` element.

use std::path::Path;

use super::{LoadError, finish, read};
use crate::PointCloud;

#[derive(Clone, Copy, PartialEq)]
enum Format {
    Ascii,
    BinaryLe,
}

/// Size in bytes of a PLY scalar type, or `None` if unknown.
fn type_size(name: &str) -> Option<usize> {
    Some(match name {
        "char" | "uchar" | "int8" | "uint8" => 1,
        "short" | "ushort" | "int16" | "uint16" => 2,
        "int" | "uint" | "int32" | "uint32" | "float" | "float32" => 4,
        "double" | "float64" => 8,
        _ => return None,
    })
}

/// Loads the vertices of a PLY file; other properties and elements are ignored.
pub fn load_ply(path: &Path) -> Result<PointCloud, LoadError> {
    let bytes = read(path)?;
    let err = |reason: String| LoadError::format(path, reason);
    let end = bytes
        .windows(11)
        .position(|w| w == b"end_header\n")
        .ok_or_else(|| err("no end_header line".into()))?;
    let header = std::str::from_utf8(&bytes[..end]).map_err(|_| err("header is not text".into()))?;
    let body = &bytes[end + 11..];
    let mut lines = header.lines().map(str::trim);
    if lines.next() != Some("ply") {
        return Err(err("not a PLY file (no 'ply' magic)".into()));
    }
    let mut format = None;
    let mut vertices: Option<usize> = None;
    let mut before_vertex = 0usize; // elements before `vertex` are not supported
    let mut props: Vec<(String, String)> = Vec::new();
    let mut in_vertex = false;
    for line in lines {
        let words: Vec<&str> = line.split_whitespace().collect();
        match words.as_slice() {
            ["format", "ascii", _] => format = Some(Format::Ascii),
            ["format", "binary_little_endian", _] => format = Some(Format::BinaryLe),
            ["format", other, _] => return Err(err(format!("unsupported format {other}"))),
            ["element", "vertex", n] => {
                vertices = Some(n.parse().map_err(|_| err(format!("bad vertex count {n}")))?);
                in_vertex = true;
            }
            ["element", ..] => {
                if vertices.is_none() {
                    before_vertex += 1;
                }
                in_vertex = false;
            }
            ["property", "list", ..] if in_vertex => return Err(err("list property in vertex".into())),
            ["property", ty, name] if in_vertex => props.push(((*ty).to_owned(), (*name).to_owned())),
            _ => {}
        }
    }
    let format = format.ok_or_else(|| err("no format line".into()))?;
    let n = vertices.ok_or_else(|| err("no vertex element".into()))?;
    if before_vertex > 0 {
        return Err(err("elements before vertex are not supported".into()));
    }
    let idx = ["x", "y", "z"].map(|a| props.iter().position(|p| p.1 == a));
    let [Some(ix), Some(iy), Some(iz)] = idx else {
        return Err(err("vertex has no x, y, z properties".into()));
    };
    let raw = match format {
        Format::Ascii => ascii(body, n, props.len(), [ix, iy, iz]).map_err(err)?,
        Format::BinaryLe => binary(body, n, &props, [ix, iy, iz]).map_err(err)?,
    };
    finish(path, raw)
}

fn ascii(body: &[u8], n: usize, nprops: usize, idx: [usize; 3]) -> Result<Vec<[f32; 3]>, String> {
    let text = std::str::from_utf8(body).map_err(|_| "vertex data is not text".to_owned())?;
    let mut out = Vec::with_capacity(n.min(body.len()));
    let mut lines = text.lines().filter(|l| !l.trim().is_empty());
    for i in 0..n {
        let line = lines
            .next()
            .ok_or_else(|| format!("truncated: {i} of {n} vertices"))?;
        let vals: Vec<&str> = line.split_whitespace().collect();
        if vals.len() < nprops {
            return Err(format!("vertex {i} has {} values, expected {nprops}", vals.len()));
        }
        let get = |k: usize| {
            vals[idx[k]]
                .parse::<f32>()
                .map_err(|_| format!("vertex {i}: bad number {}", vals[idx[k]]))
        };
        out.push([get(0)?, get(1)?, get(2)?]);
    }
    Ok(out)
}

fn binary(
    body: &[u8],
    n: usize,
    props: &[(String, String)],
    idx: [usize; 3],
) -> Result<Vec<[f32; 3]>, String> {
    let mut offsets = Vec::with_capacity(props.len());
    let mut record = 0;
    for (ty, name) in props {
        offsets.push(record);
        record += type_size(ty).ok_or_else(|| format!("unknown type {ty} of property {name}"))?;
    }
    let need = n.checked_mul(record).ok_or("vertex count too large")?;
    if body.len() < need {
        return Err(format!(
            "truncated: {n} vertices need {need} bytes, found {}",
            body.len()
        ));
    }
    let read = |rec: &[u8], k: usize| -> Result<f32, String> {
        let (ty, off) = (props[idx[k]].0.as_str(), offsets[idx[k]]);
        let b = &rec[off..];
        match ty {
            "float" | "float32" => Ok(f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
            "double" | "float64" => {
                Ok(f64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]]) as f32)
            }
            other => Err(format!("unsupported coordinate type {other}")),
        }
    };
    body[..need]
        .chunks_exact(record)
        .map(|rec| Ok([read(rec, 0)?, read(rec, 1)?, read(rec, 2)?]))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(name: &str, bytes: &[u8]) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("exoplan-ply-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join(name);
        std::fs::write(&p, bytes).unwrap();
        p
    }

    #[test]
    fn ascii_and_binary_agree() {
        let header = |fmt: &str| {
            format!(
                "ply\nformat {fmt} 1.0\nelement vertex 2\nproperty float x\nproperty uchar r\nproperty float y\nproperty double z\nelement face 0\nproperty list uchar int vertex_indices\nend_header\n"
            )
        };
        let mut text = header("ascii").into_bytes();
        text.extend_from_slice(b"1.5 7 2.5 3.5\n-1 0 0 4\n");
        let a = load_ply(&write("a.ply", &text)).unwrap();
        let mut bin = header("binary_little_endian").into_bytes();
        for (x, r, y, z) in [(1.5f32, 7u8, 2.5f32, 3.5f64), (-1.0, 0, 0.0, 4.0)] {
            bin.extend_from_slice(&x.to_le_bytes());
            bin.push(r);
            bin.extend_from_slice(&y.to_le_bytes());
            bin.extend_from_slice(&z.to_le_bytes());
        }
        let b = load_ply(&write("b.ply", &bin)).unwrap();
        assert_eq!(a, b);
        assert_eq!(a.points, vec![[1.5, 2.5, 3.5], [-1.0, 0.0, 4.0]]);
    }

    #[test]
    fn malformed_files_are_named_errors() {
        let cases: [(&str, &[u8], &str); 4] = [
            ("t1.ply", b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 2 3\n", "truncated"),
            ("t2.ply", b"plx\nend_header\n", "magic"),
            ("t3.ply", b"ply\nformat binary_big_endian 1.0\nend_header\n", "unsupported format"),
            ("t4.ply", b"ply\nformat binary_little_endian 1.0\nelement vertex 5\nproperty float x\nproperty float y\nproperty float z\nend_header\nabc", "truncated"),
        ];
        for (name, bytes, needle) in cases {
            let p = write(name, bytes);
            let e = load_ply(&p).unwrap_err().to_string();
            assert!(e.contains(needle) && e.contains(name), "{e}");
        }
    }
}
