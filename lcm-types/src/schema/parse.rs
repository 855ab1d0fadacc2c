//! The `.lcm` parser: comments stripped, tokens, structs and constants.

use super::{Dim, Member, PRIMITIVES, Struct};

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

pub(super) fn tokens(src: &str) -> Vec<String> {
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
