//! The command line: `inspect` and `convert` (more subcommands join as the app grows).
//!
//! Every failure exits with status 1 and one message that names the file and the problem.

use std::ffi::OsString;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context as _, bail};
use clap::{Parser, Subcommand};
use geosketch_core::column::with_bottoms;
use geosketch_core::file::{load_scene, save_scene};
use geosketch_core::scene::LayerRole;
use geosketch_core::{Model, Scene};
use serde_json::{Value, json};

#[derive(Parser, Debug)]
#[command(
    name = "geosketch",
    version,
    about = "Sketch subsurface geology in 3D: inspect and convert scene files."
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Print the layers a scene makes with their volumes, or one column, as JSON.
    Inspect {
        /// The scene file (.json or .gsk).
        scene: PathBuf,
        /// Print the column of the grid cell that contains this map point instead (metres).
        #[arg(long, value_name = "X,Y")]
        column: Option<String>,
    },
    /// Convert a scene between .json and .gsk (chosen by the extensions).
    Convert {
        /// The scene to read.
        input: PathBuf,
        /// The file to write; written atomically, an existing file is replaced.
        output: PathBuf,
    },
}

/// Runs the command line on `args` (the program name first).
pub(crate) fn run(args: impl IntoIterator<Item = OsString>) -> ExitCode {
    let cli = match Cli::try_parse_from(args) {
        Ok(cli) => cli,
        Err(e) => {
            // Help and version go to stdout with success; anything else is a bad argument.
            let code = if e.use_stderr() { 1 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    let result = match cli.command {
        None => {
            let mut out = std::io::stdout();
            let _ = writeln!(
                out,
                "geosketch {}: try `geosketch inspect assets/scenes/composite.json` or `geosketch --help`.",
                env!("CARGO_PKG_VERSION")
            );
            Ok(())
        }
        Some(Command::Inspect { scene, column }) => inspect(&scene, column.as_deref()),
        Some(Command::Convert { input, output }) => convert(&input, &output),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
    }
}

fn print_json(value: &Value) -> anyhow::Result<()> {
    let mut out = std::io::stdout().lock();
    let written = serde_json::to_writer_pretty(&mut out, value)
        .map_err(std::io::Error::from)
        .and_then(|()| writeln!(out));
    match written {
        // A reader that stops early (`| head`) is not an error of ours.
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        other => Ok(other?),
    }
}

fn inspect(path: &Path, column: Option<&str>) -> anyhow::Result<()> {
    let scene = load_scene(path)?;
    let point = column.map(parse_point).transpose()?;
    let model = Model::new(scene).with_context(|| path.display().to_string())?;
    let value = match point {
        None => layers_json(&model),
        Some((x, y)) => column_json(&model, x, y).with_context(|| path.display().to_string())?,
    };
    print_json(&value)
}

fn parse_point(text: &str) -> anyhow::Result<(f64, f64)> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    let numbers: Option<Vec<f64>> = parts
        .iter()
        .map(|p| p.parse::<f64>().ok().filter(|v| v.is_finite()))
        .collect();
    match numbers.as_deref() {
        Some([x, y]) => Ok((*x, *y)),
        _ => bail!("--column expects X,Y in metres, e.g. --column 500,250; got {text:?}"),
    }
}

fn layers_json(model: &Model) -> Value {
    let scene = model.scene();
    let volumes = model.layer_volumes_m3();
    let layers: Vec<Value> = scene
        .layers()
        .iter()
        .map(|layer| {
            let event = &scene.events[layer.event];
            let mut entry = json!({
                "event": layer.event,
                "step": layer.step,
                "kind": event.kind.name(),
                "role": match layer.role { LayerRole::Deposit => "deposit", LayerRole::Fill => "fill" },
                "material": scene.material(layer.material).name,
                "color": layer.color.to_string(),
                "volume_m3": volumes.get(&layer.id).copied().unwrap_or(0.0),
            });
            if let Some(name) = &event.name {
                entry["name"] = json!(name);
            }
            entry
        })
        .collect();
    json!({ "layers": layers })
}

fn column_json(model: &Model, x: f64, y: f64) -> anyhow::Result<Value> {
    let scene: &Scene = model.scene();
    let [lx, ly, _] = scene.grid.size_m;
    let Some((i, j)) = scene.grid.column_containing(x, y) else {
        bail!("the point ({x}, {y}) is outside the box, which spans 0..{lx} x 0..{ly} m");
    };
    let layers = scene.layers();
    let intervals: Vec<Value> = with_bottoms(model.column(i, j))
        .map(|(bottom, iv)| {
            let info = layers.iter().find(|l| l.id == iv.layer());
            json!({
                "event": info.map(|l| l.event),
                "step": iv.step,
                "material": info.map(|l| scene.material(l.material).name.clone()),
                "bottom": bottom,
                "top": iv.top,
            })
        })
        .collect();
    let mut value = json!({ "x": x, "y": y, "intervals": intervals });
    if let Some((bottom, top)) = model.sea_over(i, j) {
        value["sea"] = json!({ "bottom": bottom, "top": top });
    }
    Ok(value)
}

fn convert(input: &Path, output: &Path) -> anyhow::Result<()> {
    let scene = load_scene(input)?;
    save_scene(output, &scene)?;
    Ok(())
}
