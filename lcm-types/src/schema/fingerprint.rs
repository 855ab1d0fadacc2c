//! lcm-gen's fingerprint of a struct: its base hash, and the hash of its members' types
//! folded in, rotated as lcm-gen does.

use std::collections::BTreeMap;

use super::{Dim, PRIMITIVES, Struct};

fn hash_update(v: i64, c: i8) -> i64 {
    ((v << 8) ^ (v >> 55)).wrapping_add(i64::from(c))
}

fn hash_string(v: i64, s: &str) -> i64 {
    let mut v = hash_update(v, s.len() as i8);
    for b in s.bytes() {
        v = hash_update(v, b as i8);
    }
    v
}

/// lcm-gen's base hash of a struct (member names, primitive types, dimensions).
pub fn base_hash(s: &Struct) -> u64 {
    let mut v: i64 = 0x1234_5678;
    for m in &s.members {
        v = hash_string(v, &m.name);
        if PRIMITIVES.contains(&m.ty.as_str()) {
            v = hash_string(v, &m.ty);
        }
        v = hash_update(v, m.dims.len() as i8);
        for d in &m.dims {
            let (mode, size) = match d {
                Dim::Const(s) => (0, s),
                Dim::Var(s) => (1, s),
            };
            v = hash_update(v, mode);
            v = hash_string(v, size);
        }
    }
    v as u64
}

/// The fingerprint on the wire: base hash plus the nested types', rotated left by one,
/// with lcm-gen's cycle guard.
pub fn fingerprint(name: &str, all: &BTreeMap<String, Struct>, parents: &mut Vec<String>) -> u64 {
    if parents.iter().any(|p| p == name) {
        return 0;
    }
    let Some(s) = all.get(name) else { return 0 };
    parents.push(name.to_owned());
    let mut h = base_hash(s);
    for m in &s.members {
        if !PRIMITIVES.contains(&m.ty.as_str()) {
            h = h.wrapping_add(fingerprint(&m.ty, all, parents));
        }
    }
    parents.pop();
    h.rotate_left(1)
}
