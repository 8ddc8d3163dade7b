//! # geosketch-shaders
//!
//! Every WGSL module of geosketch, as `&'static str`, each with `common.wgsl` (shared structs
//! and the model's formulas in `f32`) prepended. One module per pipeline:
//!
//! - [`EVALUATE`]: the GPU engine, evaluating the columns of dirty tiles.
//! - [`BOUNDS`]: the max-mip pyramid the ray caster skips empty space with.
//! - [`RAYCAST`]: the renderer (entry `raycast`) and its fixed-step baseline (entry `march`).
//! - [`RESOLVE`]: supersampled linear colour to 8-bit sRGB.
//!
//! Each module documents its bind groups at its top. The tests parse and validate every module
//! with naga.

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
    include_str!("raycast.wgsl")
);

/// The resolve pass: anti-aliasing and sRGB encoding.
pub const RESOLVE: &str = include_str!("resolve.wgsl");

/// Every module with its name, for validation.
pub const ALL: &[(&str, &str)] = &[
    ("evaluate", EVALUATE),
    ("bounds", BOUNDS),
    ("raycast", RAYCAST),
    ("resolve", RESOLVE),
];

#[cfg(test)]
mod tests {
    use super::*;

    fn validate(name: &str, source: &str) {
        let module = naga::front::wgsl::parse_str(source).unwrap_or_else(|e| {
            panic!("{name}.wgsl does not parse:\n{}", e.emit_to_string(source))
        });
        naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::default(),
        )
        .validate(&module)
        .unwrap_or_else(|e| {
            panic!(
                "{name}.wgsl does not validate:\n{}",
                e.emit_to_string(source)
            )
        });
    }

    #[test]
    fn every_module_validates() {
        assert!(!ALL.is_empty());
        for (name, source) in ALL {
            validate(name, source);
        }
    }

    #[test]
    fn a_broken_module_is_caught() {
        let broken = format!("{EVALUATE}\nfn oops() -> f32 {{ return 1u; }}");
        let parsed = naga::front::wgsl::parse_str(&broken);
        let invalid = match parsed {
            Err(_) => true,
            Ok(module) => naga::valid::Validator::new(
                naga::valid::ValidationFlags::all(),
                naga::valid::Capabilities::default(),
            )
            .validate(&module)
            .is_err(),
        };
        assert!(invalid);
    }
}
