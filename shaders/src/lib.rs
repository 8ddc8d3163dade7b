//! # geosketch-shaders
//!
//! Every WGSL module of geosketch, as `&'static str`, each with `common.wgsl` (shared structs
//! and the model's formulas in `f32`) prepended. One module per pipeline:
//!
//! - [`EVALUATE`]: the GPU engine, evaluating the columns of dirty tiles.
//!
//! Each module documents its bind groups at its top. The tests parse and validate every module
//! with naga.

/// Shared declarations, prepended to every module.
pub const COMMON: &str = include_str!("common.wgsl");

/// The GPU engine: relative values and the column semantics for the dirty tiles.
pub const EVALUATE: &str = concat!(include_str!("common.wgsl"), include_str!("evaluate.wgsl"));

/// Every module with its name, for validation.
pub const ALL: &[(&str, &str)] = &[("evaluate", EVALUATE)];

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
