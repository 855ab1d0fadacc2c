//! `.lcm` schemas: parsing, lcm-gen's fingerprint, and Rust code generation. Used by the
//! build script (the schemas in `lcm/` are the source of truth) and by tests.

use std::collections::BTreeMap;

/// One array dimension.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Dim {
    /// A literal size (`[3]`) or a named constant's value.
    Const(String),
    /// A size held by an earlier member (`[n]`).
    Var(String),
}

/// One member of a struct.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Member {
    /// Type as written, qualified with the package for non-primitives.
    pub ty: String,
    /// Member name.
    pub name: String,
    /// Dimensions, outermost first.
    pub dims: Vec<Dim>,
}

/// A struct.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Struct {
    /// Package.
    pub package: String,
    /// Name.
    pub name: String,
    /// Constants `(type, name, value)`.
    pub consts: Vec<(String, String, String)>,
    /// Members in order.
    pub members: Vec<Member>,
}

impl Struct {
    /// `package.name`.
    pub fn full_name(&self) -> String {
        format!("{}.{}", self.package, self.name)
    }
}

/// LCM's primitive types.
pub const PRIMITIVES: [&str; 9] = [
    "int8_t", "int16_t", "int32_t", "int64_t", "byte", "float", "double", "string", "boolean",
];

fn strip_comments(src: &str) -> String {
    let mut out = String::new();
    let mut rest = src;
    while !rest.is_empty() {
        if let Some(r) = rest.strip_prefix("//") {
            rest = r.find('\n').map_or("", |i| &r[i..]);
        } else if let Some(r) = rest.strip_prefix("/*") {
            rest = r.find("*/").map_or("", |i| &r[i + 2..]);
        } else {
            let c = rest.chars().next().unwrap_or(' ');
            out.push(c);
            rest = &rest[c.len_utf8()..];
        }
    }
    out
}

fn tokens(src: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    for c in strip_comments(src).chars() {
        if c.is_alphanumeric() || c == '_' || c == '.' || c == '-' {
            cur.push(c);
        } else {
            if !cur.is_empty() {
                out.push(std::mem::take(&mut cur));
            }
            if !c.is_whitespace() {
                out.push(c.to_string());
            }
        }
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

/// Parses one `.lcm` file (a package line and structs).
pub fn parse(src: &str) -> Result<Vec<Struct>, String> {
    let t = tokens(src);
    let mut i = 0;
    let mut package = String::new();
    let mut out = Vec::new();
    let next = |i: &mut usize| -> Result<String, String> {
        let s = t.get(*i).cloned().ok_or("unexpected end of schema")?;
        *i += 1;
        Ok(s)
    };
    let expect = |i: &mut usize, want: &str| -> Result<(), String> {
        let got = t.get(*i).cloned().unwrap_or_default();
        *i += 1;
        if got == want {
            Ok(())
        } else {
            Err(format!("expected `{want}`, found `{got}`"))
        }
    };
    while i < t.len() {
        match next(&mut i)?.as_str() {
            "package" => {
                package = next(&mut i)?;
                expect(&mut i, ";")?;
            }
            "struct" => {
                let name = next(&mut i)?;
                expect(&mut i, "{")?;
                let mut s = Struct {
                    package: package.clone(),
                    name,
                    consts: Vec::new(),
                    members: Vec::new(),
                };
                loop {
                    let tok = next(&mut i)?;
                    if tok == "}" {
                        break;
                    }
                    if tok == "const" {
                        let ty = next(&mut i)?;
                        loop {
                            let cname = next(&mut i)?;
                            expect(&mut i, "=")?;
                            let val = next(&mut i)?;
                            s.consts.push((ty.clone(), cname, val));
                            if next(&mut i)? == ";" {
                                break;
                            }
                        }
                        continue;
                    }
                    let ty = if PRIMITIVES.contains(&tok.as_str()) || tok.contains('.') {
                        tok
                    } else {
                        format!("{package}.{tok}")
                    };
                    let mname = next(&mut i)?;
                    let mut dims = Vec::new();
                    loop {
                        match next(&mut i)?.as_str() {
                            ";" => break,
                            "[" => {
                                let size = next(&mut i)?;
                                expect(&mut i, "]")?;
                                if size.chars().all(|c| c.is_ascii_digit()) {
                                    dims.push(Dim::Const(size));
                                } else if let Some(c) = s.consts.iter().find(|c| c.1 == size) {
                                    dims.push(Dim::Const(c.2.clone()));
                                } else if s.members.iter().any(|m| m.name == size && m.dims.is_empty()) {
                                    dims.push(Dim::Var(size));
                                } else {
                                    return Err(format!("{}: unknown array size `{size}`", s.name));
                                }
                            }
                            other => {
                                return Err(format!("{}: unexpected `{other}` after member {mname}", s.name));
                            }
                        }
                    }
                    s.members.push(Member {
                        ty,
                        name: mname,
                        dims,
                    });
                }
                out.push(s);
            }
            other => return Err(format!("unexpected `{other}`")),
        }
    }
    Ok(out)
}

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn type_names_and_tokens() {
        assert_eq!(type_ident("exo.point_cloud_t"), "PointCloudT");
        assert_eq!(
            tokens("int32_t n; // x\nfloat p[n][3];"),
            [
                "int32_t", "n", ";", "float", "p", "[", "n", "]", "[", "3", "]", ";"
            ]
        );
    }
}
