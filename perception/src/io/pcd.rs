//! PCD files. pcd-rs parses the header and decodes ascii and binary_compressed data;
//! `binary` data, the common sensor dump, is read straight from the bytes at the
//! offsets of x, y, z (pcd-rs's record-by-record reader is several times slower there).

use std::io::Cursor;
use std::path::Path;

use pcd_rs::{DataKind, DynReader, PcdMeta, ValueKind};

use super::{LoadError, finish, read};
use crate::PointCloud;

/// Loads the x, y, z fields of a PCD file; other fields are ignored.
pub fn load_pcd(path: &Path) -> Result<PointCloud, LoadError> {
    let bytes = read(path)?;
    let mut cursor = Cursor::new(bytes.as_slice());
    let meta =
        PcdMeta::from_reader(&mut cursor).map_err(|e| LoadError::format(path, format!("bad header: {e}")))?;
    let xyz = ["x", "y", "z"].map(|name| meta.field_defs.iter().position(|f| f.name == name));
    let [Some(ix), Some(iy), Some(iz)] = xyz else {
        return Err(LoadError::format(path, "no x, y, z fields"));
    };
    let raw = if meta.data == DataKind::Binary {
        let header_len = cursor.position() as usize;
        binary_xyz(path, &meta, &bytes[header_len..], [ix, iy, iz])?
    } else {
        dynamic_xyz(path, &bytes, [ix, iy, iz])?
    };
    finish(path, raw)
}

fn binary_xyz(path: &Path, meta: &PcdMeta, data: &[u8], idx: [usize; 3]) -> Result<Vec<[f32; 3]>, LoadError> {
    let mut offsets = Vec::with_capacity(meta.field_defs.len());
    let mut record = 0usize;
    for f in meta.field_defs.iter() {
        offsets.push(record);
        record += f.kind.byte_size() * f.count as usize;
    }
    let kinds = idx.map(|i| meta.field_defs.fields[i].kind);
    if let Some(other) = kinds
        .iter()
        .find(|k| !matches!(k, ValueKind::F32 | ValueKind::F64))
    {
        return Err(LoadError::format(
            path,
            format!("unsupported type {other:?} for a coordinate"),
        ));
    }
    let n = meta.num_points as usize;
    let need = n
        .checked_mul(record)
        .ok_or_else(|| LoadError::format(path, "POINTS too large"))?;
    if data.len() < need {
        return Err(LoadError::format(
            path,
            format!(
                "truncated data: {} points of {record} bytes need {need} bytes, found {}",
                n,
                data.len()
            ),
        ));
    }
    let off = idx.map(|i| offsets[i]);
    let records = data[..need].chunks_exact(record);
    // The offsets and sizes come from the header, whose record length covers them.
    let f32_at = |rec: &[u8], o: usize| {
        let mut b = [0u8; 4];
        b.copy_from_slice(&rec[o..o + 4]);
        f32::from_le_bytes(b)
    };
    if kinds.iter().all(|k| *k == ValueKind::F32) {
        return Ok(records
            .map(|r| [f32_at(r, off[0]), f32_at(r, off[1]), f32_at(r, off[2])])
            .collect());
    }
    let value = |rec: &[u8], k: usize| match kinds[k] {
        ValueKind::F32 => f32_at(rec, off[k]),
        _ => {
            let mut b = [0u8; 8];
            b.copy_from_slice(&rec[off[k]..off[k] + 8]);
            f64::from_le_bytes(b) as f32
        }
    };
    Ok(records.map(|r| [value(r, 0), value(r, 1), value(r, 2)]).collect())
}

fn dynamic_xyz(path: &Path, bytes: &[u8], idx: [usize; 3]) -> Result<Vec<[f32; 3]>, LoadError> {
    let reader = DynReader::from_reader(Cursor::new(bytes) as Cursor<&[u8]>)
        .map_err(|e| LoadError::format(path, e.to_string()))?;
    let mut out = Vec::new();
    for rec in reader {
        let rec = rec.map_err(|e| LoadError::format(path, e.to_string()))?;
        let coord = |i: usize| -> Result<f32, LoadError> {
            rec.0
                .get(i)
                .and_then(|f| f.to_value::<f32>())
                .ok_or_else(|| LoadError::format(path, format!("field {i} is not a single float")))
        };
        out.push([coord(idx[0])?, coord(idx[1])?, coord(idx[2])?]);
    }
    Ok(out)
}
