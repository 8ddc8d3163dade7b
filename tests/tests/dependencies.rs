//! The dependency direction of the workspace (CONVENTIONS.md): `core` without its `gpu`
//! feature and `input` never depend on wgpu, winit or egui; only `platform` and `app` touch
//! winit; only `app` touches egui.

#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "a failing test panics"
)]

use std::collections::{BTreeMap, BTreeSet};
use std::process::Command;

use serde_json::Value;

/// Every package reachable from `root` through normal (not dev or build) dependencies.
fn closure(packages: &BTreeMap<String, Vec<String>>, root: &str) -> BTreeSet<String> {
    let mut seen = BTreeSet::new();
    let mut stack = vec![root.to_string()];
    while let Some(p) = stack.pop() {
        if seen.insert(p.clone()) {
            stack.extend(packages.get(&p).into_iter().flatten().cloned());
        }
    }
    seen
}

fn graph(features: &[&str]) -> BTreeMap<String, Vec<String>> {
    let mut cmd = Command::new(env!("CARGO"));
    cmd.args(["metadata", "--format-version", "1", "--manifest-path"])
        .arg(geosketch_tests::repo_root().join("Cargo.toml"));
    if !features.is_empty() {
        cmd.arg("--features").arg(features.join(","));
    }
    let out = cmd.output().expect("cargo metadata runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let meta: Value = serde_json::from_slice(&out.stdout).unwrap();
    let names: BTreeMap<&str, &str> = meta["packages"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| (p["id"].as_str().unwrap(), p["name"].as_str().unwrap()))
        .collect();
    meta["resolve"]["nodes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|node| {
            let name = names[node["id"].as_str().unwrap()].to_string();
            let deps = node["deps"]
                .as_array()
                .unwrap()
                .iter()
                .filter(|d| {
                    d["dep_kinds"]
                        .as_array()
                        .unwrap()
                        .iter()
                        .any(|k| k["kind"].is_null())
                })
                .map(|d| names[d["pkg"].as_str().unwrap()].to_string())
                .collect();
            (name, deps)
        })
        .collect()
}

fn assert_free_of(graph: &BTreeMap<String, Vec<String>>, krate: &str, forbidden: &[&str]) {
    let deps = closure(graph, krate);
    for f in forbidden {
        assert!(!deps.contains(*f), "{krate} depends on {f}");
    }
}

#[test]
fn dependencies_point_one_way() {
    let g = graph(&[]);
    assert!(g.contains_key("geosketch-core"), "the workspace has a core");
    assert_free_of(&g, "geosketch-core", &["wgpu", "winit", "egui"]);
    assert_free_of(
        &g,
        "geosketch-input",
        &["wgpu", "winit", "egui", "geosketch-core"],
    );
    assert_free_of(&g, "geosketch-shaders", &["wgpu", "winit", "egui"]);
    assert_free_of(&g, "geosketch-platform", &["egui"]);
    for (name, _) in g.iter().filter(|(n, _)| n.starts_with("geosketch")) {
        if name != "geosketch" {
            assert_free_of(&g, name, &["egui"]);
        }
        if name != "geosketch" && name != "geosketch-platform" {
            assert_free_of(&g, name, &["winit"]);
        }
    }
}
