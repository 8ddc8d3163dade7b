//! The dependency direction of the workspace (ARCHITECTURE.md): `core` without its `gpu`
//! feature and `input` never depend on wgpu, winit or egui, and `input` uses core only
//! without that feature; only `platform` and `app` touch
//! winit; only `app` touches egui.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "a failing test panics"
)]

use std::collections::BTreeSet;
use std::process::Command;

/// The names of every package `krate` depends on through normal (not dev or build)
/// dependencies, on any target, with the crate's default features only.
fn dependencies(krate: &str, features: &[&str]) -> BTreeSet<String> {
    let mut cmd = Command::new(env!("CARGO"));
    cmd.args(["tree", "-p", krate, "-e", "normal", "--target", "all"])
        .args(["--prefix", "none", "--format", "{p}", "--manifest-path"])
        .arg(geosketch_tests::repo_root().join("Cargo.toml"));
    if !features.is_empty() {
        cmd.arg("--features").arg(features.join(","));
    }
    let out = cmd.output().expect("cargo tree runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .filter_map(|l| l.split_whitespace().next().map(str::to_string))
        .filter(|name| name != krate)
        .collect()
}

fn assert_free_of(krate: &str, features: &[&str], forbidden: &[&str]) {
    let deps = dependencies(krate, features);
    for f in forbidden {
        assert!(!deps.contains(*f), "{krate} depends on {f}");
    }
}

#[test]
fn dependencies_point_one_way() {
    assert_free_of(
        "geosketch-core",
        &[],
        &["wgpu", "winit", "egui", "geosketch-platform"],
    );
    assert_free_of(
        "geosketch-core",
        &["gpu"],
        &["winit", "egui", "geosketch-platform"],
    );
    // The pen pipeline measures with core's plane geometry (core without its GPU feature).
    assert_free_of(
        "geosketch-input",
        &[],
        &["wgpu", "winit", "egui", "geosketch-platform"],
    );
    assert_free_of("geosketch-shaders", &[], &["wgpu", "winit", "egui"]);
    assert_free_of("geosketch-platform", &[], &["egui", "geosketch-core"]);
    assert_free_of("geosketch-tests", &[], &["egui", "winit"]);
    // The check itself can fail: with its feature, core does reach wgpu.
    assert!(dependencies("geosketch-core", &["gpu"]).contains("wgpu"));
}
