//! `.lcm` schemas: the parsed form ([`Struct`]), the parser, lcm-gen's fingerprint, and
//! the Rust code generation. Used by the build script (the schemas in `lcm/` are the
//! source of truth) and by tests.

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

mod codegen;
mod fingerprint;
mod parse;

pub use codegen::{generate, type_ident};
pub use fingerprint::{base_hash, fingerprint};
pub use parse::parse;

#[cfg(test)]
mod tests {
    use super::*;
    use parse::tokens;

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
