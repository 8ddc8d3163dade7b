//! # geosketch-shaders
//!
//! Every WGSL module of geosketch, as `&'static str`, each with `common.wgsl` (shared structs
//! and the model's formulas in `f32`) prepended. One module per pipeline:
//!
//! - [`EVALUATE`]: the GPU engine, evaluating the columns of dirty tiles.
//! - [`BOUNDS`]: the max-mip pyramid the ray caster skips empty space with.
//! - [`RAYCAST`]: the renderer (entry `raycast`) and its fixed-step baseline (entry `march`),
//!   with the rock patterns of `patterns.wgsl`.
//! - [`RESOLVE`]: supersampled linear colour to 8-bit sRGB.
//! - [`SQUEEZE`]: how much compaction squeezed each interval, for the rock patterns.
//!
//! Each module documents its bind groups at its top. [`validate`] parses and validates a module
//! with naga, as a driver will, and the tests hold every module to it; [`struct_size`] reads a
//! struct's size from the WGSL itself, so that the Rust side's `#[repr(C)]` structs can be
//! tested against it.

/// Shared declarations, prepended to every module.
pub const COMMON: &str = include_str!("common.wgsl");

/// The GPU engine: relative values and the column semantics for the dirty tiles.
pub const EVALUATE: &str = concat!(include_str!("common.wgsl"), include_str!("evaluate.wgsl"));

/// The max-mip pyramid: per-column bounds, level 0 over quads, and the levels above.
pub const BOUNDS: &str = concat!(
    include_str!("common.wgsl"),
    include_str!("scene.wgsl"),
    include_str!("bounds.wgsl")
);

/// The ray caster and its fixed-step baseline.
pub const RAYCAST: &str = concat!(
    include_str!("common.wgsl"),
    include_str!("scene.wgsl"),
    include_str!("patterns.wgsl"),
    include_str!("raycast.wgsl")
);

/// The resolve pass: anti-aliasing and sRGB encoding.
pub const RESOLVE: &str = include_str!("resolve.wgsl");

/// Each interval's compaction squeeze, from the columns with and without compaction.
pub const SQUEEZE: &str = concat!(include_str!("common.wgsl"), include_str!("squeeze.wgsl"));

/// Every module with its name, for validation.
pub const ALL: &[(&str, &str)] = &[
    ("evaluate", EVALUATE),
    ("bounds", BOUNDS),
    ("raycast", RAYCAST),
    ("resolve", RESOLVE),
    ("squeeze", SQUEEZE),
];

/// Parses and validates a WGSL module with naga, as the GPU driver will: the message names the
/// module and shows the error in its source.
pub fn validate(name: &str, source: &str) -> Result<(), String> {
    let module = parse(name, source)?;
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::default(),
    )
    .validate(&module)
    .map_err(|e| {
        format!(
            "{name}.wgsl does not validate:\n{}",
            e.emit_to_string(source)
        )
    })?;
    Ok(())
}

/// The size in bytes of the struct `name` as the WGSL `source` declares it.
pub fn struct_size(source: &str, name: &str) -> Result<usize, String> {
    let module = parse("module", source)?;
    module
        .types
        .iter()
        .find(|(_, t)| t.name.as_deref() == Some(name))
        .ok_or_else(|| format!("no struct {name} in the module"))
        .and_then(|(_, t)| match t.inner {
            naga::TypeInner::Struct { span, .. } => Ok(span as usize),
            _ => Err(format!("{name} is not a struct")),
        })
}

fn parse(name: &str, source: &str) -> Result<naga::Module, String> {
    naga::front::wgsl::parse_str(source)
        .map_err(|e| format!("{name}.wgsl does not parse:\n{}", e.emit_to_string(source)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_module_validates() {
        assert_eq!(ALL.len(), 5);
        for (name, source) in ALL {
            if let Err(e) = validate(name, source) {
                panic!("{e}");
            }
        }
    }

    #[test]
    fn a_broken_module_is_caught() {
        // A type error that parses: validation must refuse it.
        let mistyped = format!("{EVALUATE}\nfn oops() -> f32 {{ return 1u; }}");
        let e = validate("mistyped", &mistyped).expect_err("a u32 returned as f32");
        assert!(e.starts_with("mistyped.wgsl does not validate"), "{e}");
        assert!(
            e.contains("oops"),
            "the message points at the function: {e}"
        );
        // A syntax error: parsing must refuse it.
        let truncated = format!("{RESOLVE}\nfn cut_short(x: f32 {{");
        let e = validate("truncated", &truncated).expect_err("an unclosed parameter list");
        assert!(e.starts_with("truncated.wgsl does not parse"), "{e}");
        // And the real module still passes, so the failures above come from the mistakes.
        assert_eq!(validate("evaluate", EVALUATE), Ok(()));
    }

    #[test]
    fn struct_sizes_follow_wgsl_layout() {
        let source = "struct A { x: f32, v: vec3<f32> }\nstruct B { m: mat4x4<f32>, k: u32 }";
        // vec3 aligns to 16 bytes; the struct rounds up to its alignment.
        assert_eq!(struct_size(source, "A"), Ok(32));
        assert_eq!(struct_size(source, "B"), Ok(80));
        assert!(struct_size(source, "C").is_err());
    }
}
