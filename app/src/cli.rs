//! The command line: `inspect`, `convert`, `merge`, `sync`, `render`, `replay`, `export`
//! (section figures, grids and layer tables) and `import-dem`.
//!
//! Every failure exits with status 1 and one message that names the file and the problem.

use std::ffi::OsString;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context as _, bail};
use clap::{Parser, Subcommand};
use geosketch_core::column::with_bottoms;
use geosketch_core::file::{SceneFormat, load_mergeable, load_scene, save_mergeable};
use geosketch_core::{Model, Scene};
use serde_json::{Value, json};

mod share;
mod web;

#[derive(Parser, Debug)]
#[command(
    name = "geosketch",
    version,
    about = "Sketch subsurface geology in 3D. With no subcommand, opens the app's window.",
    args_conflicts_with_subcommands = true
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    #[command(flatten)]
    window: WindowArgs,
}

/// Options of the app's window.
#[derive(clap::Args, Debug)]
struct WindowArgs {
    /// A scene to open (.json or .gsk); without one the last session is resumed, or an
    /// example scene opened.
    scene: Option<PathBuf>,
    /// The folder for autosave and session files (default: the platform's
    /// application-data folder, or $GEOSKETCH_DATA_DIR).
    #[arg(long, value_name = "DIR")]
    data_dir: Option<PathBuf>,
    /// Recover the sketch of a session that crashed, without asking.
    #[arg(long)]
    recover: bool,
    /// Play a pen recording into the window once it is open.
    #[arg(long, value_name = "RECORDING")]
    play: Option<PathBuf>,
    /// Save the scene as this file once the recording has played.
    #[arg(long, value_name = "FILE")]
    save_as: Option<PathBuf>,
    /// Quit once the recording has played (and the scene is saved).
    #[arg(long)]
    quit: bool,
    /// Window size in points.
    #[arg(long, value_name = "WxH", default_value = "1400x900")]
    window_size: String,
    /// UI scale: 1 for a desk, 1.5 to 2.5 for a classroom's pen display.
    #[arg(long, default_value_t = 1.0)]
    ui_scale: f32,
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
    /// Merge copies of one scene edited apart (on a tablet and a laptop, say) into one that
    /// has the edits of every copy. Copies that share no history are joined side by side.
    Merge {
        /// The copies (.gsk, which keep their merge history, or .json), two or more.
        #[arg(required = true, num_args = 2..)]
        scenes: Vec<PathBuf>,
        /// The merged scene to write (.gsk or .json); written atomically.
        #[arg(long)]
        out: PathBuf,
    },
    /// Keep copies of a scene on devices of the local network in sync, live: one device
    /// serves, the others join.
    #[command(subcommand)]
    Sync(share::SyncCommand),
    /// Serve the browser app (built with ./web/build) to the browsers of this machine and
    /// its network: prints the address to open.
    Web(web::WebArgs),
    /// Render a scene to a PNG image, with any GPU adapter (the software one included).
    Render(RenderArgs),
    /// Make a film of the scene's history: each event appears in turn, grown over its own
    /// time (a layer thickening, a river cutting down, a fault slipping), drawn as render
    /// draws with the camera held still, written as an animated PNG or a folder of frames.
    Animate(AnimateArgs),
    /// Replay a pen recording through the sketching tools and write the resulting scene.
    Replay {
        /// The recording (JSON lines).
        recording: PathBuf,
        /// The scene to sketch on (default: an empty 1 km box).
        #[arg(long)]
        scene: Option<PathBuf>,
        /// The scene file to write (.json or .gsk).
        #[arg(long)]
        out: PathBuf,
    },
    /// Export a scene for other tools, by the extension of --out: .svg, a vertical section
    /// drawn as a figure (the layers filled with their colours and rock patterns,
    /// boundaries, faults, a legend and a scale bar); .asc, an ESRI ASCII grid of the top
    /// surface or of one event's top or thickness, for GIS; .vtu, a VTK unstructured grid of
    /// the model's cells (each interval of each column a hexahedron, with its layer, event and
    /// material), for ParaView; .glb (glTF 2.0, for Blender and web viewers) or .obj (with its
    /// .mtl beside it), each layer a closed solid in its colour, optionally cut open and
    /// exploded; .ts, each layer's top as a GOCAD TSurf, for structural modellers; .csv, the
    /// layers and their volumes (what `inspect` lists), for spreadsheets.
    Export(ExportArgs),
    /// Start a scene on a digital elevation model (an ESRI ASCII grid, .asc, or a single-band
    /// GeoTIFF, .tif): the box spans the model, the ground up to its elevations is the first
    /// event, and everything sketched later deposits on it and erodes it.
    ImportDem(ImportDemArgs),
}

#[derive(clap::Args, Debug)]
struct ImportDemArgs {
    /// The elevation model (.asc or .tif); a large one is averaged down to 512 x 512 cells,
    /// cells without data are filled from their neighbours.
    dem: PathBuf,
    /// The scene to write (.json, which names the elevation model beside it, or .gsk, which
    /// holds it).
    #[arg(long)]
    out: PathBuf,
    /// Columns along the model's longer side.
    #[arg(long, default_value_t = 256)]
    columns: u32,
    /// What the ground is made of: a material of the palette or a new one of that name.
    #[arg(long, default_value = "bedrock")]
    material: String,
    /// The elevation of the box's floor, metres (default: below the lowest elevation by half
    /// the relief, 10 m at least).
    #[arg(long, allow_negative_numbers = true)]
    datum: Option<f64>,
}

#[derive(clap::Args, Debug)]
struct ExportArgs {
    /// The scene file (.json or .gsk).
    scene: PathBuf,
    /// Of a scene with several interpretations (*Fork* in the app), the one to draw, by
    /// name (default: the one the file opens on).
    #[arg(long, value_name = "NAME")]
    interpretation: Option<String>,
    /// The file to write (.svg, .asc, .vtu, .glb, .obj, .ts or .csv); written atomically.
    #[arg(long)]
    out: PathBuf,
    /// Of a .glb or .obj model, the block east of this x removed (metres from the box's west
    /// side; with --cut-y, the block south-east of both).
    #[arg(long, value_name = "M")]
    cut_x: Option<f64>,
    /// Of a .glb or .obj model, the block south of this y removed (metres from its south side).
    #[arg(long, value_name = "M")]
    cut_y: Option<f64>,
    /// Of a .glb or .obj model, the exploded view: each layer raised this many metres above
    /// the one below it.
    #[arg(long, value_name = "M", default_value_t = 0.0)]
    exploded: f64,
    /// Of an .asc grid, what it holds: top (the height of the top surface above the box's
    /// floor), top:EVENT (the top of what an event laid down, no data where there is none) or
    /// thickness:EVENT; EVENT is the event's index in the list (0 the oldest) or its name.
    #[arg(long, default_value = "top", value_name = "WHAT")]
    grid: String,
    /// The section's ends, X0,Y0,X1,Y1 (map metres; seen with X0,Y0 on the left).
    #[arg(long, value_name = "X0,Y0,X1,Y1", conflicts_with = "face")]
    section: Option<String>,
    /// A side face of the block instead, seen from outside: south, east, north or west.
    #[arg(long)]
    face: Option<String>,
    /// Vertical exaggeration (0.1 to 20).
    #[arg(long, default_value_t = 1.0)]
    exaggeration: f64,
    /// The section's width in the drawing, pixels.
    #[arg(long, default_value_t = 1000.0)]
    width: f64,
    /// Flat colours, without rock patterns (of an .svg figure or a .glb model).
    #[arg(long)]
    no_patterns: bool,
    /// Leave the legend out.
    #[arg(long)]
    no_legend: bool,
    /// How patterns follow dipping and folded layers: turn (turned with the bedding, the
    /// symbols keep their shape) or shear (moved up and down with the base).
    #[arg(long, default_value = "turn", value_parser = ["turn", "shear"])]
    patterns_follow: String,
    /// The title over the section (default: its ends).
    #[arg(long)]
    title: Option<String>,
}

#[derive(clap::Args, Debug)]
struct AnimateArgs {
    /// The scene file (.json or .gsk).
    scene: PathBuf,
    /// Of a scene with several interpretations (*Fork* in the app), the one to film, by
    /// name (default: the one the file opens on).
    #[arg(long, value_name = "NAME")]
    interpretation: Option<String>,
    /// The film: FILM.gif, an animated GIF (plays everywhere; 256 colours chosen for the
    /// film, dithered), FILM.png, an animated PNG (browsers and slides play it, every colour
    /// kept), or a folder for numbered PNG frames (a name without an extension). Made beside
    /// it and put in place when the last frame is written.
    #[arg(long)]
    out: PathBuf,
    /// Frames per second (1 to 60; a GIF 1 to 50).
    #[arg(long, default_value_t = 12)]
    fps: u32,
    /// The story to film, by name; `history` films each event in turn. Default: the scene's
    /// first story, or its history when it has none.
    #[arg(long, value_name = "NAME")]
    story: Option<String>,
    /// Seconds each event takes to appear (a film of the history).
    #[arg(long, value_name = "S", default_value_t = 1.0)]
    seconds_per_event: f64,
    /// Seconds the whole scene is held at the end.
    #[arg(long, value_name = "S", default_value_t = 2.0)]
    hold: f64,
    /// How the frames look (the size defaults to 800x500 here).
    #[command(flatten)]
    look: Look,
}

#[derive(clap::Args, Debug)]
struct RenderArgs {
    /// The scene file (.json or .gsk).
    scene: PathBuf,
    /// Of a scene with several interpretations (*Fork* in the app), the one to draw, by
    /// name (default: the one the file opens on).
    #[arg(long, value_name = "NAME")]
    interpretation: Option<String>,
    /// The PNG file to write.
    #[arg(long)]
    out: PathBuf,
    /// How the image looks.
    #[command(flatten)]
    look: Look,
    /// Time slider: show the model at event T (the first T events).
    #[arg(long, value_name = "T")]
    time: Option<usize>,
    /// final: the final geometry of the layers of the first T events; state: the true
    /// model after the first T events.
    #[arg(long, value_name = "MODE", default_value = "final")]
    time_mode: String,
}

/// How an image of the block looks: its size, the camera, cuts and views, patterns, legend,
/// sampling and the engine (`render` and `animate`).
#[derive(clap::Args, Debug)]
struct Look {
    /// Image size in pixels (default 1200x800).
    #[arg(long, value_name = "WxH")]
    size: Option<String>,
    /// Camera preset: oblique, map, south or east; or a section seen face-on,
    /// section:X0,Y0,X1,Y1 (map metres, the viewer on the right walking from X0,Y0 to X1,Y1),
    /// with ,E after it for a vertical exaggeration E.
    #[arg(long, value_name = "VIEW")]
    view: Option<String>,
    /// Camera looking at the box centre from AZIMUTH (compass degrees), ELEVATION (degrees
    /// above the horizon) and DISTANCE (metres).
    #[arg(
        long,
        value_name = "AZIMUTH_DEG,ELEVATION_DEG,DISTANCE",
        allow_hyphen_values = true
    )]
    camera: Option<String>,
    /// Vertical cutting plane: x=X removes the block east of X, y=Y the block south of Y;
    /// both together remove the south-east corner. May be given twice.
    #[arg(long = "cut", value_name = "x=X|y=Y")]
    cuts: Vec<String>,
    /// Exploded view: the gap between consecutive layers, metres.
    #[arg(long, value_name = "GAP_M", allow_negative_numbers = true)]
    exploded: Option<f64>,
    /// Vertical exaggeration of the block, 1 to 10 (a section view takes its own, from
    /// --view section:...,E).
    #[arg(long, value_name = "E", allow_negative_numbers = true)]
    exaggeration: Option<f64>,
    /// Staircase view: each layer cut back further than the one below.
    #[arg(long)]
    staircase: bool,
    /// Flat colours, without the rock patterns of each lithology.
    #[arg(long)]
    no_patterns: bool,
    /// The rock patterns on the top surface too (in plan view).
    #[arg(long)]
    patterns_on_top: bool,
    /// How patterns follow dipping layers: turn (a brick's joints square to the bedding) or
    /// shear (joints vertical).
    #[arg(long, default_value = "turn", value_parser = ["turn", "shear"])]
    patterns_follow: String,
    /// The top surface coloured by its height (hypsometric tints from the floor to the box's
    /// height) instead of by its layer.
    #[arg(long)]
    height_colours: bool,
    /// The legend of the materials beside the block, on the right of the image (the block
    /// takes the rest of its width).
    #[arg(long)]
    legend: bool,
    /// Rays per pixel along each axis (1 to 4); 2 gives 4 samples per pixel.
    #[arg(long, value_name = "N", default_value_t = 2)]
    supersample: u32,
    /// Lines and rock patterns this many times their screen size (0.25 to 64); auto sizes
    /// them for the image's height as the default 800 pixels tall image has them, so a print
    /// of 6000x4000 looks like the default image, only sharper.
    #[arg(long, value_name = "S", default_value = "auto")]
    ink_scale: String,
    /// Evaluation engine: auto (the GPU engine, else the CPU), gpu or cpu.
    #[arg(long, value_name = "ENGINE", default_value = "auto")]
    engine: String,
}

/// Runs the command line on `args` (the program name first).
pub fn run(args: impl IntoIterator<Item = OsString>) -> ExitCode {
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
        None => open_window(cli.window),
        Some(Command::Inspect { scene, column }) => inspect(&scene, column.as_deref()),
        Some(Command::Convert { input, output }) => convert(&input, &output),
        Some(Command::Merge { scenes, out }) => merge(&scenes, &out),
        Some(Command::Sync(command)) => share::run(command),
        Some(Command::Web(args)) => web::run(args),
        Some(Command::Render(args)) => render(&args),
        Some(Command::Animate(args)) => animate(&args),
        Some(Command::Replay {
            recording,
            scene,
            out,
        }) => replay(&recording, scene.as_deref(), &out),
        Some(Command::Export(args)) => export(&args),
        Some(Command::ImportDem(args)) => import_dem(&args),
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

fn open_window(args: WindowArgs) -> anyhow::Result<()> {
    if let Some(scene) = &args.scene
        && !scene.exists()
    {
        bail!(
            "{}: no such scene file (the subcommands are inspect, convert, merge, sync, render, animate, replay, export and web; see --help)",
            scene.display()
        );
    }
    let (w, h) = parse_size(&args.window_size).context("--window-size")?;
    let size = [w, h];
    if !(0.5..=3.0).contains(&args.ui_scale) {
        bail!(
            "--ui-scale must be between 0.5 and 3; got {}",
            args.ui_scale
        );
    }
    let options = crate::shell::Options {
        data_dir: args.data_dir,
        open: args.scene,
        recover: args.recover,
        play: args.play,
        save_as: args.save_as,
        quit: args.quit,
    };
    crate::window::run(options, size, args.ui_scale)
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
                "role": layer.role.name(),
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
    let faults: Vec<Value> = scene
        .events
        .iter()
        .enumerate()
        .filter_map(|(index, e)| match &e.kind {
            geosketch_core::EventKind::Fault(f) => {
                let sum = geosketch_core::fault::FaultSurface::new(f).summary();
                let mut entry = json!({
                    "event": index,
                    "type": sum.kind.name(),
                    "dip_deg": sum.dip_deg,
                    "throw_m": sum.throw_m,
                    "heave_m": sum.heave_m,
                });
                if let Some(name) = &e.name {
                    entry["name"] = json!(name);
                }
                Some(entry)
            }
            _ => None,
        })
        .collect();
    let mut out = json!({ "layers": layers });
    if !faults.is_empty() {
        out["faults"] = json!(faults);
    }
    if let Some(c) = &scene.compaction {
        out["compaction"] = json!({"strength": c.strength, "mode": c.mode.name()});
    }
    out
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

fn parse_size(text: &str) -> anyhow::Result<(u32, u32)> {
    let parsed = text
        .split_once(['x', 'X'])
        .and_then(|(w, h)| Some((w.trim().parse::<u32>().ok()?, h.trim().parse::<u32>().ok()?)));
    match parsed {
        Some((w, h)) if (1..=16384).contains(&w) && (1..=16384).contains(&h) => Ok((w, h)),
        _ => bail!(
            "--size expects WxH in pixels, each 1 to 16384, e.g. --size 1200x800; got {text:?}"
        ),
    }
}

/// `--ink-scale` for an image `height` pixels tall.
fn ink_scale(look: &Look, height: u32) -> anyhow::Result<f64> {
    match look.ink_scale.trim() {
        "auto" => Ok((f64::from(height) / 800.0).max(1.0)),
        text => match text.parse::<f64>() {
            Ok(s) if (0.25..=64.0).contains(&s) => Ok(s),
            _ => bail!("--ink-scale expects auto or a number from 0.25 to 64; got {text:?}"),
        },
    }
}

/// The scene of a file, or of one of its interpretations, named.
fn load_interpretation(path: &Path, name: Option<&str>) -> anyhow::Result<Scene> {
    let Some(name) = name else {
        return Ok(load_scene(path)?);
    };
    let copy = load_mergeable(path, crate::document::fresh_replica())?;
    let list = copy.alternatives();
    let Some(found) = list.iter().find(|a| a.name == name.trim()) else {
        let names: Vec<String> = list.iter().map(|a| format!("{:?}", a.name)).collect();
        bail!(
            "{}: no interpretation named {name:?}; it has {}",
            path.display(),
            names.join(", ")
        );
    };
    copy.alternative_scene(found.id).with_context(|| {
        format!(
            "{}: the interpretation {name:?} has no scene",
            path.display()
        )
    })
}

/// Says on stderr what a JSON file leaves out of a forked scene.
fn warn_json_keeps_one(out: &Path, copy: &geosketch_core::merge::Mergeable) {
    let list = copy.alternatives();
    if list.len() > 1 && SceneFormat::of_path(out).ok() == Some(SceneFormat::Json) {
        let open = list.iter().find(|a| a.open).map_or("", |a| a.name.as_str());
        eprintln!(
            "note: {} holds only the interpretation {open:?}: JSON keeps one; .gsk keeps all {}",
            out.display(),
            list.len()
        );
    }
}

/// The legend of `scene` when `--legend` asks for it, its panel taken from the right of the
/// image `settings` draws (the block keeps the rest).
fn legend_beside(
    look: &Look,
    scene: &Scene,
    settings: &mut crate::render::RenderSettings,
) -> anyhow::Result<Option<crate::render::legend::Legend>> {
    if !look.legend {
        return Ok(None);
    }
    let panel = crate::render::legend::panel_width(settings.height);
    if settings.width < 2 * panel {
        bail!(
            "an image {} pixels wide is too narrow for the legend; give --size at least {} wide",
            settings.width,
            2 * panel
        );
    }
    settings.width -= panel;
    Ok(Some(crate::render::legend::Legend::of(
        scene,
        !look.no_patterns,
        look.height_colours,
    )))
}

fn animate(args: &AnimateArgs) -> anyhow::Result<()> {
    use crate::film::{Film, FilmWriter, Tale, Timing};

    // Everything about the arguments is checked before any work is done.
    let look = &args.look;
    let view = RenderView::from_look(look, "final", "800x500")?;
    crate::film::FilmFormat::of_path(&args.out)?.check_fps(args.fps)?;
    let timing = Timing {
        fps: args.fps,
        per_event_s: args.seconds_per_event,
        hold_s: args.hold,
    };
    let scene = load_interpretation(&args.scene, args.interpretation.as_deref())?;
    let (mut settings, scene) = view.settings(scene, look, None)?;
    let tale = Tale::of(&scene, args.story.as_deref())?;
    let times = tale.times(&scene, &timing)?;
    let size = [settings.width, settings.height];
    let legend = legend_beside(look, &scene, &mut settings)?;
    let started = std::time::Instant::now();
    let gpu = geosketch_platform::Gpu::headless()?;
    let mut film = FilmWriter::create(&args.out, size, times.len(), args.fps)?;
    let told = match tale {
        Tale::History => "the history".to_string(),
        Tale::Story(s) => format!("the story {:?}", s.name),
    };
    let engine = Film {
        scene: &scene,
        settings: &settings,
        legend: legend.as_ref(),
        engine: view.engine,
        tale,
        times: &times,
    }
    .draw(&gpu, &mut film, &mut |done, total| {
        eprint!("\rframe {done} of {total}");
        if done == total {
            eprintln!();
        }
        true
    })?;
    if crate::film::FilmFormat::of_path(&args.out)? == crate::film::FilmFormat::Gif {
        eprintln!("choosing the film's 256 colours and writing its frames");
    }
    film.finish()?;
    let s = started.elapsed().as_secs_f64();
    eprintln!(
        "wrote {} ({told}: {} frames of {} x {}, {:.1} s at {} frames a second) on {}, {engine} engine, in {s:.2} s ({:.0} ms a frame)",
        args.out.display(),
        times.len(),
        size[0],
        size[1],
        times.len() as f64 / f64::from(args.fps),
        args.fps,
        gpu.describe(),
        s * 1e3 / times.len() as f64
    );
    Ok(())
}

fn render(args: &RenderArgs) -> anyhow::Result<()> {
    use crate::engine::Engine;
    use crate::render::{Renderer, Traversal};

    // Everything about the arguments is checked before any work is done.
    let look = &args.look;
    let view = RenderView::from_look(look, &args.time_mode, "1200x800")?;
    if args
        .out
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
        != Some("png")
    {
        bail!("--out must name a .png file; got {}", args.out.display());
    }
    let scene = load_interpretation(&args.scene, args.interpretation.as_deref())?;
    let (mut settings, shown) = view.settings(scene, look, args.time)?;
    let legend = legend_beside(look, &shown, &mut settings)?;
    let started = std::time::Instant::now();
    let gpu = geosketch_platform::Gpu::headless()?;
    let engine = Engine::new(&gpu, shown, view.engine)?;
    let renderer = Renderer::new(&gpu.device, &gpu.queue)?;
    // A compacted scene's patterns are drawn in the sketched thicknesses.
    let sketched = match crate::engine::sketched_scene(engine.scene()) {
        Some(s) if settings.style.patterns => Some(Engine::new(&gpu, s, view.engine)?),
        _ => None,
    };
    let mut drawing = match &sketched {
        Some(twin) => renderer.prepare_compacted(
            engine.scene(),
            engine.columns(),
            twin.columns(),
            &settings,
            crate::render::TILE_PX,
        )?,
        None => renderer.prepare_in_tiles(
            engine.scene(),
            engine.columns(),
            &settings,
            crate::render::TILE_PX,
        )?,
    };
    renderer.frame_model(&mut drawing)?;
    let frame = renderer.render_in_tiles(&mut drawing, Traversal::MaxMip, &mut |done, total| {
        if total > 1 {
            eprint!("\rdrawing tile {done} of {total}");
            if done == total {
                eprintln!();
            }
        }
    })?;
    let drawn = engine.scene();
    let frame = if drawn.annotations.is_empty()
        || settings.style.exploded_gap_m > 0.0
        || settings.style.staircase
    {
        frame
    } else {
        // The annotations where the camera sees their points, as the app draws them.
        let model = geosketch_core::Model::new(drawn.clone())?;
        let overlay = crate::render::overlay::Overlay {
            annotations: drawn.annotations.clone(),
            visible: crate::editor::annotate::visibility(drawn, &model, drawing.settings()),
        };
        crate::render::overlay::draw(
            frame,
            &overlay,
            &drawing.world_to_clip(),
            settings.ink_scale as f32,
        )
    };
    let frame = match &legend {
        Some(l) => crate::render::legend::compose(&frame, l),
        None => frame,
    };
    frame.save_png(&args.out)?;
    eprintln!(
        "wrote {} ({} x {}) on {}, {} engine, in {:.2} s",
        args.out.display(),
        frame.width,
        frame.height,
        gpu.describe(),
        engine.name(),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

fn export(args: &ExportArgs) -> anyhow::Result<()> {
    use geosketch_core::geometry::Face;
    use geosketch_core::section::Section;
    use geosketch_core::svg::{Follow, SvgOptions, section_svg};

    let extension = args
        .out
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let scene = load_interpretation(&args.scene, args.interpretation.as_deref())?;
    match extension.as_deref() {
        Some("svg") => {}
        Some("asc") => return export_grid(args, scene),
        Some("csv") => return export_csv(args, scene),
        Some("vtu") => {
            let started = std::time::Instant::now();
            let model = Model::new(scene).with_context(|| format!("{}", args.scene.display()))?;
            let bytes = geosketch_core::interchange::vtk::model_vtu(&model);
            return write_export(&args.out, &bytes, started);
        }
        Some(format @ ("glb" | "obj" | "ts")) => return export_mesh(args, scene, format),
        _ => bail!(
            "--out must name an .svg (section figure), .asc (ESRI ASCII grid), .vtu (VTK cells), .glb or .obj (3D model), .ts (GOCAD horizons) or .csv (layers and volumes) file, not {}",
            args.out.display()
        ),
    }
    let section = match (&args.section, &args.face) {
        (Some(text), None) => {
            let numbers: Vec<f64> = text
                .split(',')
                .map(|p| p.trim().parse::<f64>())
                .collect::<Result<_, _>>()
                .ok()
                .filter(|n: &Vec<f64>| n.len() == 4)
                .with_context(|| {
                    format!("--section expects X0,Y0,X1,Y1 in metres, got {text:?}")
                })?;
            Section {
                from: [numbers[0], numbers[1]],
                to: [numbers[2], numbers[3]],
            }
        }
        (None, Some(name)) => {
            let face = match name.as_str() {
                "south" => Face::South,
                "east" => Face::East,
                "north" => Face::North,
                "west" => Face::West,
                _ => bail!("--face expects south, east, north or west, got {name:?}"),
            };
            crate::section::SectionView::face(face, scene.grid.size_m)
                .context("a side face")?
                .section
        }
        _ => bail!("give the section with --section X0,Y0,X1,Y1 or --face NAME"),
    };
    let options = SvgOptions {
        width_px: args.width,
        exaggeration: args.exaggeration,
        patterns: !args.no_patterns,
        legend: !args.no_legend,
        title: args.title.clone(),
        follow: if args.patterns_follow == "shear" {
            Follow::Shear
        } else {
            Follow::Turn
        },
    };
    let started = std::time::Instant::now();
    let model = Model::new(scene).with_context(|| format!("{}", args.scene.display()))?;
    let svg = section_svg(&model, &section, &options).map_err(anyhow::Error::msg)?;
    write_export(&args.out, svg.as_bytes(), started)
}

/// `export SCENE --out MODEL.glb|.obj|.ts`: the layers as meshes.
fn export_mesh(args: &ExportArgs, scene: Scene, format: &str) -> anyhow::Result<()> {
    use geosketch_core::interchange::mesh::{MeshOptions, model_mesh};
    use geosketch_core::interchange::{gltf, obj, tsurf};
    let started = std::time::Instant::now();
    let model = Model::new(scene).with_context(|| format!("{}", args.scene.display()))?;
    let options = MeshOptions {
        cut_x: args.cut_x,
        cut_y: args.cut_y,
        exploded_gap_m: args.exploded,
        ..MeshOptions::default()
    };
    let mesh = model_mesh(&model, &options).map_err(anyhow::Error::msg)?;
    if mesh.layers.is_empty() {
        bail!("{} shows no layer to export", args.scene.display());
    }
    match format {
        "glb" => write_export(
            &args.out,
            &gltf::model_glb(&mesh, !args.no_patterns),
            started,
        ),
        "ts" => write_export(&args.out, tsurf::model_tsurf(&mesh).as_bytes(), started),
        _ => {
            let mtl_path = args.out.with_extension("mtl");
            let mtl_name = mtl_path
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            let (text, mtl) = obj::model_obj(&mesh, &mtl_name);
            write_export(&mtl_path, mtl.as_bytes(), started)?;
            write_export(&args.out, text.as_bytes(), started)
        }
    }
}

/// Writes an export atomically and says how large it is and how long it took since `started`.
fn write_export(out: &Path, bytes: &[u8], started: std::time::Instant) -> anyhow::Result<()> {
    geosketch_core::file::write_atomic(out, bytes)
        .with_context(|| format!("writing {}", out.display()))?;
    eprintln!(
        "wrote {} ({} kB) in {:.2} s",
        out.display(),
        bytes.len().div_ceil(1024),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

/// `import-dem DEM --out SCENE`: a scene on an elevation model.
fn import_dem(args: &ImportDemArgs) -> anyhow::Result<()> {
    use geosketch_core::interchange::dem;
    let started = std::time::Instant::now();
    let name = args
        .dem
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .with_context(|| format!("{} names no file", args.dem.display()))?;
    let bytes =
        std::fs::read(&args.dem).with_context(|| format!("reading {}", args.dem.display()))?;
    let read = dem::read_dem(&name, &bytes).map_err(anyhow::Error::msg)?;
    let report = read.report();
    let scene = dem::terrain_scene(
        &name,
        read.elevations,
        args.columns,
        &args.material,
        args.datum,
    )
    .map_err(anyhow::Error::msg)
    .with_context(|| format!("making a scene of {}", args.dem.display()))?;
    geosketch_core::file::save_scene(&args.out, &scene)?;
    let g = &scene.grid;
    let geosketch_core::EventKind::Terrain(t) = &scene.events[0].kind else {
        bail!("the scene's first event is not its terrain");
    };
    let [lo, hi] = t.elevations.range().unwrap_or_default();
    eprintln!(
        "wrote {}: {:.0} x {:.0} m on {} x {} columns, elevations {lo:.1} to {hi:.1} m above a floor at {:.1} m, the box {:.0} m high{}, in {:.2} s",
        args.out.display(),
        g.size_m[0],
        g.size_m[1],
        g.columns[0],
        g.columns[1],
        t.datum_m,
        g.size_m[2],
        if report.is_empty() {
            String::new()
        } else {
            format!("; {report}")
        },
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

/// `export SCENE --out GRID.asc`: a grid of the model for GIS.
fn export_grid(args: &ExportArgs, scene: Scene) -> anyhow::Result<()> {
    use geosketch_core::interchange::{GridOf, model_grid};
    let event = |name: &str| -> anyhow::Result<geosketch_core::EventUid> {
        let by_index = name.parse::<usize>().ok().and_then(|k| scene.events.get(k));
        let by_name = || {
            scene
                .events
                .iter()
                .find(|e| e.name.as_deref() == Some(name))
        };
        by_index.or_else(by_name).map(|e| e.uid).with_context(|| {
            format!(
                "no event {name:?}: give its index (0 to {}) or its name",
                scene.events.len().saturating_sub(1)
            )
        })
    };
    let of = match args.grid.split_once(':') {
        None if args.grid == "top" => GridOf::Top,
        Some(("top", e)) => GridOf::LayerTop(event(e)?),
        Some(("thickness", e)) => GridOf::Thickness(event(e)?),
        _ => bail!(
            "--grid expects top, top:EVENT or thickness:EVENT, got {:?}",
            args.grid
        ),
    };
    let started = std::time::Instant::now();
    let model = Model::new(scene).with_context(|| format!("{}", args.scene.display()))?;
    let text = model_grid(&model, of).to_text();
    write_export(&args.out, text.as_bytes(), started)
}

/// `export SCENE --out LAYERS.csv`: the layers `inspect` lists, one row each.
fn export_csv(args: &ExportArgs, scene: Scene) -> anyhow::Result<()> {
    let model = Model::new(scene).with_context(|| format!("{}", args.scene.display()))?;
    let text = layers_csv(&layers_json(&model));
    geosketch_core::file::write_atomic(&args.out, text.as_bytes())
        .with_context(|| format!("writing {}", args.out.display()))?;
    eprintln!(
        "wrote {} ({} layers)",
        args.out.display(),
        text.lines().count() - 1
    );
    Ok(())
}

/// The layers of [`layers_json`] as CSV (RFC 4180: a header row, fields with a comma, a
/// quote or a line break quoted, quotes doubled).
fn layers_csv(inspected: &Value) -> String {
    const FIELDS: [&str; 8] = [
        "event",
        "step",
        "name",
        "kind",
        "role",
        "material",
        "color",
        "volume_m3",
    ];
    let quote = |v: &Value| {
        let text = match v {
            Value::Null => String::new(),
            Value::String(s) => s.clone(),
            other => other.to_string(),
        };
        if text.contains([',', '"', '\n', '\r']) {
            format!("\"{}\"", text.replace('"', "\"\""))
        } else {
            text
        }
    };
    let mut out = FIELDS.join(",");
    out.push_str("\r\n");
    for layer in inspected["layers"].as_array().into_iter().flatten() {
        let row: Vec<String> = FIELDS.iter().map(|f| quote(&layer[*f])).collect();
        out.push_str(&row.join(","));
        out.push_str("\r\n");
    }
    out
}

/// What `geosketch render` draws, from its arguments (those that need the scene are checked
/// in [`RenderView::settings`]).
struct RenderView {
    size: (u32, u32),
    engine: crate::engine::EngineChoice,
    preset: crate::camera::Preset,
    /// `--camera`: azimuth, elevation (degrees) and distance (metres).
    camera_angles: Option<(f64, f64, f64)>,
    /// `--exaggeration`: the block's vertical exaggeration.
    exaggeration: f64,
    /// `--time-mode state`: the true state at the time (else the final layers).
    state_mode: bool,
    /// `--view section:...`: the section seen face-on.
    section: Option<crate::section::SectionView>,
}

impl RenderView {
    fn from_look(look: &Look, time_mode: &str, default_size: &str) -> anyhow::Result<RenderView> {
        use crate::camera::Preset;
        use crate::engine::EngineChoice;
        let size = parse_size(look.size.as_deref().unwrap_or(default_size))?;
        let engine = EngineChoice::from_name(&look.engine)
            .with_context(|| format!("--engine expects auto, gpu or cpu; got {:?}", look.engine))?;
        if look.view.is_some() && look.camera.is_some() {
            bail!("use either --view or --camera, not both");
        }
        let section = match look.view.as_deref().map(crate::section::SectionView::parse) {
            Some(Some(parsed)) => Some(parsed.map_err(anyhow::Error::msg)?),
            _ => None,
        };
        let preset = match &look.view {
            None => Preset::Oblique,
            Some(_) if section.is_some() => Preset::Oblique,
            Some(v) => Preset::from_name(v).with_context(|| {
                format!(
                    "--view expects oblique, map, south, east or section:X0,Y0,X1,Y1; got {v:?}"
                )
            })?,
        };
        let camera_angles = look.camera.as_deref().map(parse_camera).transpose()?;
        let state_mode = match time_mode {
            "final" => false,
            "state" => true,
            other => bail!("--time-mode expects final or state; got {other:?}"),
        };
        if let Some(gap) = look.exploded
            && !(gap.is_finite() && gap >= 0.0)
        {
            bail!("--exploded expects a gap of zero or more metres; got {gap}");
        }
        if !(1..=4).contains(&look.supersample) {
            bail!("--supersample expects 1 to 4; got {}", look.supersample);
        }
        ink_scale(look, 800)?;
        let exaggeration = look.exaggeration.unwrap_or(1.0);
        if !crate::camera::EXAGGERATION_RANGE.contains(&exaggeration) {
            bail!("--exaggeration must be 1 to 10, got {exaggeration}");
        }
        if look.exaggeration.is_some() && section.is_some() {
            bail!("a section view takes its exaggeration from --view section:X0,Y0,X1,Y1,E");
        }
        Ok(RenderView {
            size,
            engine,
            preset,
            camera_angles,
            exaggeration,
            state_mode,
            section,
        })
    }

    /// The render settings for `scene`, and the scene to evaluate (cut to the time slider's
    /// moment in the true-state mode).
    fn settings(
        &self,
        scene: Scene,
        look: &Look,
        time: Option<usize>,
    ) -> anyhow::Result<(crate::render::RenderSettings, Scene)> {
        use crate::camera::{Camera, Projection};
        let (width, height) = self.size;
        let [lx, ly, lz] = scene.grid.size_m;
        let (cut_x, cut_y) = parse_cuts(&look.cuts, scene.grid.size_m)?;
        if let Some(t) = time
            && t > scene.events.len()
        {
            bail!(
                "--time {t} is past the last event: the scene has {} events",
                scene.events.len()
            );
        }
        let aspect = f64::from(width) / f64::from(height);
        let camera = match self.camera_angles {
            Some((azimuth_deg, elevation_deg, distance_m)) => Camera {
                azimuth_deg,
                elevation_deg,
                distance_m,
                target: [lx / 2.0, ly / 2.0, lz * 0.4],
                projection: Projection::Perspective {
                    fov_y_deg: crate::camera::FOV_Y_DEG,
                },
                exaggeration: self.exaggeration,
            },
            None => Camera::preset_exaggerated(
                self.preset,
                scene.grid.size_m,
                aspect,
                self.exaggeration,
            ),
        };
        let mut settings = crate::render::RenderSettings::new(width, height, camera);
        if self.camera_angles.is_none() {
            settings.frame = Some(self.preset);
        }
        settings.section = self.section;
        settings.supersample = look.supersample;
        settings.ink_scale = ink_scale(look, height)?;
        settings.cut_x = cut_x;
        settings.cut_y = cut_y;
        settings.style.exploded_gap_m = look.exploded.unwrap_or(0.0);
        settings.style.staircase = look.staircase;
        settings.style.patterns = !look.no_patterns;
        settings.style.patterns_on_top = look.patterns_on_top;
        settings.style.patterns_turn = look.patterns_follow == "turn";
        settings.style.height_colours = look.height_colours;
        // The time slider: the true state evaluates the first T events; the final geometry
        // hides the layers of later events.
        let shown = match (time, self.state_mode) {
            (Some(t), true) => scene.truncated(t),
            (Some(t), false) => {
                settings.style.visible_events = Some(t);
                scene
            }
            (None, _) => scene,
        };
        Ok((settings, shown))
    }
}

/// `--camera AZIMUTH_DEG,ELEVATION_DEG,DISTANCE`.
fn parse_camera(text: &str) -> anyhow::Result<(f64, f64, f64)> {
    let numbers: Option<Vec<f64>> = text
        .split(',')
        .map(|p| p.trim().parse::<f64>().ok().filter(|v| v.is_finite()))
        .collect();
    match numbers.as_deref() {
        Some([az, el, dist]) if (-90.0..=90.0).contains(el) && *dist > 0.0 => Ok((*az, *el, *dist)),
        _ => bail!(
            "--camera expects AZIMUTH_DEG,ELEVATION_DEG,DISTANCE with elevation between -90 and 90 and a positive distance, e.g. --camera 135,30,2500; got {text:?}"
        ),
    }
}

/// `--cut x=X` and `--cut y=Y`, each at most once and inside the box of `size_m`.
fn parse_cuts(cuts: &[String], size_m: [f64; 3]) -> anyhow::Result<(Option<f64>, Option<f64>)> {
    let [lx, ly, _] = size_m;
    let (mut cut_x, mut cut_y) = (None, None);
    for cut in cuts {
        let (axis, value) = cut
            .split_once('=')
            .and_then(|(a, v)| Some((a.trim(), v.trim().parse::<f64>().ok()?)))
            .with_context(|| {
                format!("--cut expects x=X or y=Y in metres, e.g. --cut x=600; got {cut:?}")
            })?;
        let (slot, extent) = match axis {
            "x" => (&mut cut_x, lx),
            "y" => (&mut cut_y, ly),
            _ => bail!("--cut expects x=X or y=Y in metres, e.g. --cut x=600; got {cut:?}"),
        };
        if !(value > 0.0 && value < extent) {
            bail!(
                "--cut {axis}={value} is outside the box, which spans 0..{extent} m along {axis}"
            );
        }
        if slot.replace(value).is_some() {
            bail!("--cut {axis}= is given twice");
        }
    }
    Ok((cut_x, cut_y))
}

fn replay(recording: &Path, base: Option<&Path>, out: &Path) -> anyhow::Result<()> {
    geosketch_core::file::SceneFormat::of_path(out)?;
    let text =
        std::fs::read_to_string(recording).with_context(|| recording.display().to_string())?;
    let recording_data = geosketch_input::Recording::parse(&text)
        .with_context(|| recording.display().to_string())?;
    let replica = crate::document::fresh_replica();
    let mut copy = match base {
        Some(path) => load_mergeable(path, replica)?,
        None => {
            let blank = Scene::blank();
            geosketch_core::merge::Mergeable::from_scene(
                &blank,
                geosketch_core::merge::ReplicaId::of_content(&blank),
                replica,
            )
        }
    };
    let (scene, log) = crate::editor::replay::replay(&recording_data, copy.scene().clone())
        .with_context(|| recording.display().to_string())?;
    copy.commit(&scene);
    warn_json_keeps_one(out, &copy);
    save_mergeable(out, &copy)?;
    let strokes: Vec<&str> = log
        .outcomes
        .iter()
        .map(|o| o.applied.as_ref().map_or("nothing", |op| op.name()))
        .collect();
    eprintln!(
        "replayed {} samples: {} strokes ({}), {} navigation gestures; wrote {}",
        recording_data.samples.len(),
        strokes.len(),
        strokes.join(", "),
        log.navigation,
        out.display()
    );
    Ok(())
}

fn convert(input: &Path, output: &Path) -> anyhow::Result<()> {
    // Through the merge registers, so that a .gsk to .gsk conversion keeps its history.
    let copy = load_mergeable(input, crate::document::fresh_replica())?;
    warn_json_keeps_one(output, &copy);
    save_mergeable(output, &copy)?;
    Ok(())
}

fn merge(scenes: &[PathBuf], out: &Path) -> anyhow::Result<()> {
    geosketch_core::file::SceneFormat::of_path(out)?;
    let replica = crate::document::fresh_replica();
    let mut copies = Vec::new();
    for path in scenes {
        copies.push((path, load_mergeable(path, replica)?));
    }
    let (first, mut merged) = copies.remove(0);
    for (path, copy) in &copies {
        if !merged.shares_history(copy) {
            eprintln!(
                "note: {} shares no history with {}: their events are joined side by side",
                path.display(),
                first.display()
            );
        }
        merged.merge(copy);
    }
    for problem in merged.hidden() {
        eprintln!("warning: left out of the merged scene: {problem}");
    }
    warn_json_keeps_one(out, &merged);
    save_mergeable(out, &merged)?;
    let scene = merged.scene();
    let interpretations = match merged.alternatives().len() {
        1 => String::new(),
        n => format!(" in the open one of {n} interpretations"),
    };
    eprintln!(
        "merged {} copies: {} events, {} materials, {} annotations{interpretations}; wrote {}",
        scenes.len(),
        scene.events.len(),
        scene.materials.len(),
        scene.annotations.len(),
        out.display()
    );
    Ok(())
}
