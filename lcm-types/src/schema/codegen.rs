//! The Rust code of the message types: one struct per schema, with its constants, its
//! encoder and its decoders (fresh and into a kept message), allocating no more than the
//! input can justify.

use std::collections::BTreeMap;

use super::fingerprint::fingerprint;
use super::{Dim, Member, PRIMITIVES, Struct};

fn rust_scalar(ty: &str) -> String {
    match ty {
        "int8_t" => "i8".into(),
        "int16_t" => "i16".into(),
        "int32_t" => "i32".into(),
        "int64_t" => "i64".into(),
        "byte" => "u8".into(),
        "float" => "f32".into(),
        "double" => "f64".into(),
        "string" => "String".into(),
        "boolean" => "bool".into(),
        other => type_ident(other),
    }
}

/// Rust type name of an LCM struct: `exo.point_cloud_t` → `PointCloudT`.
pub fn type_ident(full: &str) -> String {
    let name = full.rsplit('.').next().unwrap_or(full);
    name.split('_')
        .map(|p| {
            let mut c = p.chars();
            c.next()
                .map_or_else(String::new, |f| f.to_uppercase().collect::<String>() + c.as_str())
        })
        .collect()
}

/// Smallest encoding of one element (bounds allocation when decoding).
fn min_size(ty: &str) -> usize {
    match ty {
        "int8_t" | "byte" | "boolean" => 1,
        "int16_t" => 2,
        "int32_t" | "float" => 4,
        "string" => 5,
        "int64_t" | "double" => 8,
        _ => 1,
    }
}

fn rust_ident(name: &str) -> String {
    match name {
        "type" | "match" | "ref" | "move" | "fn" | "mod" | "use" | "loop" | "box" | "self" => {
            format!("r#{name}")
        }
        _ => name.to_owned(),
    }
}

/// Generates the Rust module for `structs` (all packages; nested types must be among them).
pub fn generate(structs: &[Struct]) -> String {
    let all: BTreeMap<String, Struct> = structs.iter().map(|s| (s.full_name(), s.clone())).collect();
    let mut out = String::new();
    for s in structs {
        let ident = type_ident(&s.name);
        let fp = fingerprint(&s.full_name(), &all, &mut Vec::new());
        out += &format!(
            "/// LCM type `{}` (generated from its `.lcm` schema).\n",
            s.full_name()
        );
        out += "#[derive(Debug, Clone, PartialEq, Default)]\n";
        out += &format!("pub struct {ident} {{\n");
        for m in &s.members {
            let mut ty = rust_scalar(&m.ty);
            for d in m.dims.iter().rev() {
                ty = match fixed_len(d) {
                    Some(n) => format!("[{ty}; {n}]"),
                    None => format!("Vec<{ty}>"),
                };
            }
            out += &format!(
                "    /// `{} {}{}`.\n",
                m.ty,
                m.name,
                m.dims
                    .iter()
                    .map(|d| match d {
                        Dim::Const(s) | Dim::Var(s) => format!("[{s}]"),
                    })
                    .collect::<String>()
            );
            out += &format!("    pub {}: {ty},\n", rust_ident(&m.name));
        }
        out += "}\n\n";
        if !s.consts.is_empty() {
            out += &format!("impl {ident} {{\n");
            for (ty, name, val) in &s.consts {
                out += &format!(
                    "    /// Schema constant.\n    pub const {name}: {} = {val};\n",
                    rust_scalar(ty)
                );
            }
            out += "}\n\n";
        }
        out += &format!("impl crate::codec::Message for {ident} {{\n");
        out += &format!("    const NAME: &'static str = \"{}\";\n", s.full_name());
        out += &format!("    const FINGERPRINT: u64 = {fp:#018x};\n\n");
        out += "    fn encode_body(&self, w: &mut Vec<u8>) -> Result<(), crate::codec::EncodeError> {\n";
        out += "        #[allow(unused_imports)]\n        use crate::codec::Put;\n";
        for m in &s.members {
            out += &encode_member(s, m);
        }
        out += "        Ok(())\n    }\n\n";
        out += "    fn decode_body(r: &mut crate::codec::Reader<'_>) -> Result<Self, crate::codec::DecodeError> {\n";
        for m in &s.members {
            out += &decode_member(m);
        }
        out += &format!(
            "        Ok(Self {{ {} }})\n    }}\n\n",
            s.members
                .iter()
                .map(|m| rust_ident(&m.name))
                .collect::<Vec<_>>()
                .join(", ")
        );
        out += "    fn decode_body_into(&mut self, r: &mut crate::codec::Reader<'_>) -> Result<(), crate::codec::DecodeError> {\n";
        for m in &s.members {
            out += &decode_member_into(m);
        }
        out += "        Ok(())\n    }\n}\n\n";
    }
    out
}

/// Constant dimensions up to this length become Rust arrays (`[f32; 3]`), as lcm-gen's
/// C and C++ make them fixed arrays; longer ones stay `Vec` (arrays beyond 32 have no
/// `Default`).
const MAX_FIXED: usize = 32;

fn fixed_len(d: &Dim) -> Option<usize> {
    match d {
        Dim::Const(n) => n.parse().ok().filter(|&n| n <= MAX_FIXED),
        Dim::Var(_) => None,
    }
}

fn size_expr(d: &Dim) -> String {
    match d {
        Dim::Const(n) => format!("{n}i64"),
        Dim::Var(v) => format!("i64::from(self.{})", rust_ident(v)),
    }
}

fn encode_member(s: &Struct, m: &Member) -> String {
    let field = format!("{}.{}", s.name, m.name);
    let mut code = String::new();
    let mut var = format!("self.{}", rust_ident(&m.name));
    let mut indent = "        ".to_owned();
    for (k, d) in m.dims.iter().enumerate() {
        if fixed_len(d).is_none() {
            code += &format!(
                "{indent}crate::codec::check_len(\"{field}\", {var}.len(), {})?;\n",
                size_expr(d)
            );
        }
        let item = format!("e{k}");
        let iter = if k == 0 { format!("&{var}") } else { var.clone() };
        code += &format!("{indent}for {item} in {iter} {{\n");
        var = item;
        indent += "    ";
    }
    let target = if m.dims.is_empty() {
        format!("&{var}")
    } else {
        var.clone()
    };
    code += &match m.ty.as_str() {
        "string" => format!("{indent}crate::codec::put_string({target}, \"{field}\", w)?;\n"),
        t if PRIMITIVES.contains(&t) => format!("{indent}({target}).put(w);\n"),
        _ => format!("{indent}crate::codec::Message::encode_body({target}, w)?;\n"),
    };
    for _ in &m.dims {
        indent.truncate(indent.len() - 4);
        code += &format!("{indent}}}\n");
    }
    code
}

fn read_scalar(ty: &str, field: &str) -> String {
    match ty {
        "int8_t" => format!("r.i8(\"{field}\")?"),
        "int16_t" => format!("r.i16(\"{field}\")?"),
        "int32_t" => format!("r.i32(\"{field}\")?"),
        "int64_t" => format!("r.i64(\"{field}\")?"),
        "byte" => format!("r.u8(\"{field}\")?"),
        "float" => format!("r.f32(\"{field}\")?"),
        "double" => format!("r.f64(\"{field}\")?"),
        "string" => format!("r.string(\"{field}\")?"),
        "boolean" => format!("r.bool(\"{field}\")?"),
        other => format!(
            "<{} as crate::codec::Message>::decode_body(r)?",
            type_ident(other)
        ),
    }
}

/// The smallest encoding of one element of each dimension of `m` (outermost first), as
/// expressions over the sizes `size` names: a level inside a variable dimension is as
/// large as that dimension's value says.
fn element_mins(m: &Member, size: fn(&Dim) -> String) -> Vec<String> {
    let mut mins = Vec::new();
    let mut min = min_size(&m.ty).to_string();
    for d in m.dims.iter().rev() {
        mins.push(min.clone());
        min = match fixed_len(d) {
            Some(len) => format!("({min}) * {}", len.max(1)),
            None => format!("usize::try_from({}).unwrap_or(0).saturating_mul({min})", size(d)),
        };
    }
    mins.reverse();
    mins
}

/// A dimension's size read into a local of `decode_body`.
fn local_size_expr(d: &Dim) -> String {
    match d {
        Dim::Const(n) => format!("{n}i64"),
        Dim::Var(v) => format!("i64::from({})", rust_ident(v)),
    }
}

/// A fixed array of `len` elements, each read by `expr`.
fn fixed_array(expr: &str, len: usize) -> String {
    format!("{{ let mut a: [_; {len}] = Default::default(); for x in a.iter_mut() {{ *x = {expr}; }} a }}")
}

fn decode_member(m: &Member) -> String {
    let id = rust_ident(&m.name);
    let field = &m.name;
    let mins = element_mins(m, local_size_expr);
    // Innermost dimension first: each level collects `count` of the level inside.
    let mut expr = read_scalar(&m.ty, field);
    for (k, d) in m.dims.iter().enumerate().rev() {
        expr = match fixed_len(d) {
            Some(len) => fixed_array(&expr, len),
            None => format!(
                "{{ let n = r.count(\"{field}\", {}, {})?; let mut v = Vec::with_capacity(n); for _ in 0..n {{ v.push({expr}); }} v }}",
                local_size_expr(d),
                mins[k]
            ),
        };
    }
    format!("        let {id} = {expr};\n")
}

/// Reads one member into `self`'s field in place: vectors and strings keep their buffers
/// (a vector of plain values is cleared and refilled; one of vectors, strings or structs
/// is cut or grown to its length and each element read in place). The reads, their order
/// and their bounds are [`decode_member`]'s, with the sizes read into `self` already.
fn decode_member_into(m: &Member) -> String {
    let mins = element_mins(m, size_expr);
    let place = format!("self.{}", rust_ident(&m.name));
    format!("        {}\n", read_into(m, &mins, 0, &place))
}

/// The statements that read dimension `k` (or the scalar, past the last) of `m` into
/// `place`.
fn read_into(m: &Member, mins: &[String], k: usize, place: &str) -> String {
    let field = &m.name;
    let Some(d) = m.dims.get(k) else {
        return match m.ty.as_str() {
            "string" => format!("r.string_into(&mut {place}, \"{field}\")?;"),
            t if PRIMITIVES.contains(&t) => format!("{place} = {};", read_scalar(t, field)),
            _ => format!("crate::codec::Message::decode_body_into(&mut {place}, r)?;"),
        };
    };
    let item = format!("(*x{k})");
    let each = format!(
        "for x{k} in {place}.iter_mut() {{ {} }}",
        read_into(m, mins, k + 1, &item)
    );
    if fixed_len(d).is_some() {
        return each;
    }
    let count = format!("let n = r.count(\"{field}\", {}, {})?;", size_expr(d), mins[k]);
    // Elements without buffers of their own (scalars, fixed arrays of scalars) are
    // pushed as read; others are read in place, so that their buffers are kept too.
    let inner = &m.dims[k + 1..];
    let plain = m.ty != "string"
        && PRIMITIVES.contains(&m.ty.as_str())
        && inner.iter().all(|d| fixed_len(d).is_some());
    if plain {
        let expr = inner.iter().rev().fold(read_scalar(&m.ty, field), |expr, d| {
            fixed_array(&expr, fixed_len(d).unwrap_or(0))
        });
        format!(
            "{{ {count} {place}.clear(); {place}.reserve(n); for _ in 0..n {{ {place}.push({expr}); }} }}"
        )
    } else {
        format!("{{ {count} {place}.resize_with(n, Default::default); {each} }}")
    }
}
