//! The command line, end to end: the real binary on real files.

#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "a failing test panics"
)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_path_buf()
}

fn geosketch(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_geosketch"))
        .args(args)
        .current_dir(root())
        .output()
        .unwrap()
}

fn json_of(out: &Output) -> Value {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("geosketch-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// Runs with bad input and returns the message; the run must fail with status 1 (not a panic).
fn failure(args: &[&str]) -> String {
    let out = geosketch(args);
    assert_eq!(
        out.status.code(),
        Some(1),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stderr).unwrap()
}

#[test]
fn inspect_lists_layers_with_volumes() {
    let v = json_of(&geosketch(&["inspect", "assets/scenes/lakes.json"]));
    let layers = v["layers"].as_array().unwrap();
    // Three constant layers and the lake's water; the empty basin makes no layer.
    assert_eq!(layers.len(), 4);
    assert_eq!(layers[0]["kind"], "layer");
    assert_eq!(layers[0]["material"], "limestone");
    assert_eq!(layers[0]["event"], 0);
    assert_eq!(layers[0]["step"], 0);
    // The limestone is untouched: 80 m over 1000 x 1000 m.
    assert!((layers[0]["volume_m3"].as_f64().unwrap() - 8.0e7).abs() < 1.0);
    assert_eq!(layers[3]["material"], "water");
    assert_eq!(layers[3]["event"], 4);
    assert!(layers[3]["volume_m3"].as_f64().unwrap() > 0.0);
}

#[test]
fn inspect_a_column() {
    let v = json_of(&geosketch(&[
        "inspect",
        "assets/scenes/lakes.json",
        "--column",
        "720,460",
    ]));
    assert_eq!(v["x"], 720.0);
    let intervals = v["intervals"].as_array().unwrap();
    let materials: Vec<&str> = intervals
        .iter()
        .map(|i| i["material"].as_str().unwrap())
        .collect();
    assert_eq!(materials, ["limestone", "shale", "water"]);
    assert_eq!(intervals[0]["bottom"], 0.0);
    assert_eq!(intervals[0]["top"], 80.0);
    assert_eq!(intervals[1]["bottom"], intervals[0]["top"]);
    assert!(v.get("sea").is_none());

    let v = json_of(&geosketch(&[
        "inspect",
        "assets/scenes/delta.json",
        "--column",
        "800,500",
    ]));
    assert_eq!(v["sea"]["top"], 150.0);
    assert_eq!(v["sea"]["bottom"], 100.0);
}

#[test]
fn convert_round_trips() {
    let gsk = temp("lakes.gsk");
    let json = temp("lakes.json");
    assert!(
        geosketch(&["convert", "assets/scenes/lakes.json", gsk.to_str().unwrap()])
            .status
            .success()
    );
    assert!(
        geosketch(&["convert", gsk.to_str().unwrap(), json.to_str().unwrap()])
            .status
            .success()
    );
    let original = std::fs::read_to_string(root().join("assets/scenes/lakes.json")).unwrap();
    assert_eq!(std::fs::read_to_string(&json).unwrap(), original);
    // The binary file is smaller than the text.
    assert!(std::fs::metadata(&gsk).unwrap().len() < original.len() as u64);
}

#[test]
fn bad_input_exits_1_with_a_message() {
    let lakes = std::fs::read_to_string(root().join("assets/scenes/lakes.json")).unwrap();
    let write = |name: &str, text: &str| {
        let p = temp(name);
        std::fs::write(&p, text).unwrap();
        p.to_str().unwrap().to_string()
    };

    let e = failure(&["inspect", "no/such/scene.json"]);
    assert!(
        e.contains("no/such/scene.json") && e.contains("No such file"),
        "{e}"
    );

    let bad = write(
        "syntax.json",
        "{\"geosketch\": 1,\n  \"grid\": {\"columns\": [4, 4],, }\n}",
    );
    let e = failure(&["inspect", &bad]);
    assert!(
        e.contains("syntax.json") && e.contains("line 2, column"),
        "{e}"
    );

    let bad = write(
        "material.json",
        &lakes.replace("\"fill\": \"water\"", "\"fill\": \"wine\""),
    );
    let e = failure(&["inspect", &bad]);
    assert!(
        e.contains("events[4] (area)") && e.contains("unknown material \"wine\""),
        "{e}"
    );

    let bad = write(
        "short.json",
        &lakes.replace(
            "\"kind\": \"layer\",\n      \"thickness\": 80.0,\n      \"material\": \"limestone\"",
            "\"kind\": \"river\", \"path\": [[1, 2]], \"width\": 5, \"depth\": 1",
        ),
    );
    let e = failure(&["inspect", &bad]);
    assert!(
        e.contains("events[0] (river): path needs at least two points"),
        "{e}"
    );

    let bad = write(
        "huge.json",
        &lakes.replace("40.0", "1e999").replace("50.0", "1e999"),
    );
    let e = failure(&["inspect", &bad]);
    assert!(e.contains("huge.json") && e.contains("line"), "{e}");

    let bad = write(
        "grid.json",
        &lakes.replace("[512, 512]", "[100000, 100000]"),
    );
    let e = failure(&["inspect", &bad]);
    assert!(e.contains("too large for memory"), "{e}");

    let e = failure(&["inspect", "assets/scenes/lakes.json", "--column", "north"]);
    assert!(e.contains("--column expects X,Y"), "{e}");
    let e = failure(&["inspect", "assets/scenes/lakes.json", "--column", "5000,1"]);
    assert!(e.contains("outside the box"), "{e}");
    let e = failure(&["inspect", "assets/scenes/lakes.json", "--colum", "5,1"]);
    assert!(e.contains("--colum"), "{e}");
    let e = failure(&["explode"]);
    assert!(e.contains("explode"), "{e}");

    let gsk = temp("damaged.gsk");
    assert!(
        geosketch(&["convert", "assets/scenes/lakes.json", gsk.to_str().unwrap()])
            .status
            .success()
    );
    let mut bytes = std::fs::read(&gsk).unwrap();
    let mid = bytes.len() / 2;
    bytes[mid] ^= 0x40;
    std::fs::write(&gsk, &bytes).unwrap();
    let e = failure(&["inspect", gsk.to_str().unwrap()]);
    assert!(e.contains("damaged file") && e.contains("checksum"), "{e}");
}

#[test]
fn a_failed_convert_changes_nothing() {
    let out = temp("kept.gsk");
    std::fs::write(&out, b"precious").unwrap();
    let e = failure(&["convert", "no/such.json", out.to_str().unwrap()]);
    assert!(e.contains("no/such.json"), "{e}");
    assert_eq!(std::fs::read(&out).unwrap(), b"precious");
}

#[test]
fn render_writes_a_png() {
    let out = temp("lakes.png");
    let run = geosketch(&[
        "render",
        "assets/scenes/lakes.json",
        "--out",
        out.to_str().unwrap(),
        "--size",
        "160x100",
        "--cut",
        "x=600",
        "--cut",
        "y=400",
    ]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let bytes = std::fs::read(&out).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    // 160 x 100, read from the IHDR chunk.
    assert_eq!(u32::from_be_bytes(bytes[16..20].try_into().unwrap()), 160);
    assert_eq!(u32::from_be_bytes(bytes[20..24].try_into().unwrap()), 100);
    // With the legend and an exaggeration: the size asked for, the legend on the right.
    let run = geosketch(&[
        "render",
        "assets/scenes/lakes.json",
        "--out",
        out.to_str().unwrap(),
        "--size",
        "400x240",
        "--legend",
        "--exaggeration",
        "3",
    ]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let image = image::open(&out).unwrap().to_rgb8();
    assert_eq!(image.dimensions(), (400, 240));
    // The panel is white but for swatches and text; the block's background is not white.
    let right = image.get_pixel(399, 239);
    assert_eq!(right.0, [255, 255, 255]);
}

#[test]
fn render_draws_the_annotations_the_camera_sees() {
    // An arrow on the top of a 60 m layer, and one on the north face, which the oblique view
    // from the south-east does not see.
    let scene = |annotations: &str| {
        format!(
            r##"{{"geosketch": 1, "grid": {{"columns": [32, 32], "size": [1000.0, 1000.0, 200.0]}},
              "materials": [{{"name": "sand", "color": "#d9b45e", "lithology": "sandstone"}}],
              "events": [{{"kind": "layer", "thickness": 60.0, "material": "sand"}}],
              "annotations": [{annotations}]}}"##
        )
    };
    let on_top =
        r##"{"kind": "arrow", "points": [[200, 500, 60], [800, 500, 60]], "color": "#1c4eb0"}"##;
    let behind =
        r##"{"kind": "arrow", "points": [[200, 1000, 30], [800, 1000, 30]], "color": "#1c4eb0"}"##;
    let blue = |annotations: &str, name: &str| {
        let file = temp(name);
        std::fs::write(&file, scene(annotations)).unwrap();
        let out = file.with_extension("png");
        let run = geosketch(&[
            "render",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--size",
            "240x160",
            "--supersample",
            "1",
        ]);
        assert!(
            run.status.success(),
            "{}",
            String::from_utf8_lossy(&run.stderr)
        );
        let image = image::open(&out).unwrap().to_rgb8();
        image.pixels().filter(|p| p.0 == [0x1c, 0x4e, 0xb0]).count()
    };
    assert!(
        blue(on_top, "top.json") > 100,
        "the arrow on the top is drawn"
    );
    assert_eq!(
        blue(behind, "behind.json"),
        0,
        "the arrow behind the block is not"
    );
}

/// A frame of an animated PNG: its pixels, and its delay (numerator, denominator).
type ApngFrame = (Vec<u8>, (u16, u16));

/// The frames of an animated PNG, and its size.
fn apng_frames(path: &Path) -> ((u32, u32), Vec<ApngFrame>) {
    let file = std::io::BufReader::new(std::fs::File::open(path).unwrap());
    let mut reader = png::Decoder::new(file).read_info().unwrap();
    let size = (reader.info().width, reader.info().height);
    let count = reader.info().animation_control().unwrap().num_frames;
    let mut frames = Vec::new();
    for _ in 0..count {
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        reader.next_frame(&mut buf).unwrap();
        let fc = reader.info().frame_control().unwrap();
        frames.push((buf, (fc.delay_num, fc.delay_den)));
    }
    (size, frames)
}

#[test]
fn animate_films_the_history_and_ends_on_the_whole_scene() {
    let film = temp("lakes-film.png");
    let last = temp("lakes-last.png");
    let look = ["--size", "96x60", "--supersample", "1", "--engine", "cpu"];
    let lakes = "assets/scenes/lakes.json";
    let mut args = vec!["animate", lakes, "--out", film.to_str().unwrap()];
    args.extend(["--fps", "4", "--seconds-per-event", "0.5", "--hold", "0"]);
    args.extend(look);
    let run = geosketch(&args);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let ((w, h), frames) = apng_frames(&film);
    // Five events of two frames each (half grown, whole), from nothing.
    assert_eq!((w, h, frames.len()), (96, 60, 11));
    assert!(frames.iter().all(|(_, delay)| *delay == (1, 4)));
    assert!(
        frames.windows(2).all(|f| f[0].0 != f[1].0),
        "every frame shows a change"
    );
    // The last frame is the scene as render draws it.
    let mut render = vec!["render", lakes, "--out", last.to_str().unwrap()];
    render.extend(look);
    assert!(geosketch(&render).status.success());
    let drawn = image::open(&last).unwrap().to_rgba8().into_raw();
    let end = &frames[10].0;
    let off = end
        .chunks(4)
        .zip(drawn.chunks(4))
        .filter(|(a, b)| a.iter().zip(*b).any(|(x, y)| x.abs_diff(*y) > 8))
        .count();
    assert!(
        off * 100 <= end.len() / 4,
        "{off} pixels differ from render's"
    );
    // The same scene films the same frames.
    assert!(geosketch(&args).status.success());
    assert_eq!(apng_frames(&film).1, frames);
    // The same film as a GIF: as many frames, each shown a quarter of a second, in one
    // palette, the last one the animated PNG's but for dithering.
    let gif = temp("lakes.gif");
    let mut as_gif = args.clone();
    as_gif[3] = gif.to_str().unwrap();
    assert!(geosketch(&as_gif).status.success());
    let mut options = gif::DecodeOptions::new();
    options.set_color_output(gif::ColorOutput::RGBA);
    let mut decoder = options
        .read_info(std::fs::File::open(&gif).unwrap())
        .unwrap();
    assert_eq!((decoder.width(), decoder.height()), (96, 60));
    let mut screen = vec![0u8; 96 * 60 * 4];
    let mut shown = 0;
    while let Some(f) = decoder.read_next_frame().unwrap() {
        assert_eq!(f.delay, 25);
        assert!(f.palette.is_none(), "one palette for the film");
        // Each frame draws over the one before (only what changed).
        let (l, t, fw) = (
            usize::from(f.left),
            usize::from(f.top),
            usize::from(f.width),
        );
        for (k, px) in f.buffer.chunks(4).enumerate() {
            let n = 4 * ((t + k / fw) * 96 + l + k % fw);
            screen[n..n + 4].copy_from_slice(px);
        }
        shown += 1;
    }
    assert_eq!(shown, 11);
    let mean_off = screen
        .iter()
        .zip(end)
        .map(|(a, b)| f64::from(a.abs_diff(*b)))
        .sum::<f64>()
        / screen.len() as f64;
    assert!(mean_off < 3.0, "the GIF's last frame is {mean_off:.1} off");
    // What a film cannot be is said before any work, and nothing is written.
    let fast = temp("lakes-fast.gif");
    let e = failure(&[
        "animate",
        lakes,
        "--out",
        fast.to_str().unwrap(),
        "--fps",
        "55",
    ]);
    assert!(e.contains("GIF plays at most 50"), "{e}");
    assert!(!fast.exists());
    let e = failure(&[
        "animate",
        lakes,
        "--out",
        temp("lakes.mp4").to_str().unwrap(),
    ]);
    assert!(e.contains(".mp4"), "{e}");
    let e = failure(&[
        "animate",
        lakes,
        "--out",
        film.to_str().unwrap(),
        "--fps",
        "0",
    ]);
    assert!(e.contains("frame rate"), "{e}");
}

#[test]
fn animate_films_a_story_by_name_and_the_history_on_request() {
    let film = temp("graben-story.png");
    let graben = "assets/scenes/graben.json";
    let mut args = vec!["animate", graben, "--out", film.to_str().unwrap()];
    args.extend(["--fps", "1", "--hold", "0", "--size", "96x60"]);
    args.extend(["--supersample", "1", "--engine", "cpu"]);
    // The scene's first story: 4 + 4 + 3 s at a frame a second, and its end.
    let run = geosketch(&args);
    let said = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{said}");
    assert!(said.contains("the story \"graben forming\""), "{said}");
    let ((w, h), frames) = apng_frames(&film);
    assert_eq!((w, h, frames.len()), (96, 60, 12));
    // It starts from nothing (the history at 0 events) and ends on the cut graben.
    // Above the caption's band.
    let rock = |f: &[u8]| {
        f[..96 * 40 * 4]
            .chunks(4)
            .filter(|p| p.iter().zip(&f[..4]).any(|(a, b)| a.abs_diff(*b) > 24))
            .count()
    };
    assert!(
        rock(&frames[0].0) * 10 < rock(&frames[4].0),
        "nothing yet at the start: {} against {}",
        rock(&frames[0].0),
        rock(&frames[4].0)
    );
    assert_ne!(
        frames[11].0, frames[8].0,
        "the last shot cuts the block open"
    );
    // By name, the same film; "history" films each event in turn.
    let mut named = args.clone();
    named.extend(["--story", "graben forming"]);
    assert!(geosketch(&named).status.success());
    assert_eq!(apng_frames(&film).1, frames);
    let mut history = args.clone();
    history.extend(["--story", "history", "--seconds-per-event", "1"]);
    assert!(geosketch(&history).status.success());
    assert_eq!(apng_frames(&film).1.len(), 6 + 1);
    let mut unknown = args.clone();
    unknown.extend(["--story", "rifting"]);
    let e = failure(&unknown);
    assert!(
        e.contains("no story named \"rifting\"") && e.contains("\"graben forming\""),
        "{e}"
    );
}

#[test]
fn render_refuses_bad_arguments() {
    let out = temp("never.png");
    let out = out.to_str().unwrap();
    let lakes = "assets/scenes/lakes.json";
    for (args, message) in [
        (vec!["--size", "big"], "--size expects WxH"),
        (vec!["--size", "0x10"], "--size expects WxH"),
        (
            vec!["--view", "top"],
            "--view expects oblique, map, south, east or section",
        ),
        (
            vec!["--view", "section:0,0,10"],
            "is not section:X0,Y0,X1,Y1",
        ),
        (vec!["--view", "section:5,5,5,5"], "at least 1 mm long"),
        (
            vec!["--camera", "10,20"],
            "--camera expects AZIMUTH_DEG,ELEVATION_DEG,DISTANCE",
        ),
        (vec!["--camera", "10,95,100"], "--camera expects"),
        (
            vec!["--view", "map", "--camera", "1,2,3"],
            "either --view or --camera",
        ),
        (vec!["--cut", "z=4"], "--cut expects x=X or y=Y"),
        (vec!["--cut", "x=5000"], "outside the box"),
        (vec!["--cut", "x=100", "--cut", "x=200"], "given twice"),
        (vec!["--exploded", "-3"], "--exploded expects"),
        (vec!["--time", "99"], "past the last event"),
        (
            vec!["--time-mode", "later"],
            "--time-mode expects final or state",
        ),
        (
            vec!["--engine", "fpga"],
            "--engine expects auto, gpu or cpu",
        ),
        (vec!["--supersample", "9"], "--supersample expects 1 to 4"),
        (
            vec!["--exaggeration", "0.5"],
            "--exaggeration must be 1 to 10",
        ),
        (
            vec!["--exaggeration", "2", "--view", "section:0,0,1000,0"],
            "takes its exaggeration",
        ),
        (
            vec!["--legend", "--size", "200x400"],
            "too narrow for the legend",
        ),
    ] {
        let mut full = vec!["render", lakes, "--out", out];
        full.extend(args.iter().copied());
        let e = failure(&full);
        assert!(e.contains(message), "{args:?}: {e}");
    }
    let e = failure(&["render", lakes, "--out", "picture.jpg"]);
    assert!(e.contains(".png"), "{e}");
    let e = failure(&["render", lakes]);
    assert!(e.contains("--out"), "{e}");
    assert!(!std::path::Path::new(out).exists());
}

#[test]
fn replay_turns_a_recording_into_a_scene() {
    let out = temp("replayed.json");
    let run = geosketch(&[
        "replay",
        "tests/recordings/river/river-000.jsonl",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let scene: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let events = scene["events"].as_array().unwrap();
    assert_eq!(events.len(), 1);
    assert_eq!(events[0]["kind"], "river");
    assert!(events[0]["path"].as_array().unwrap().len() > 5);
    // Onto a base scene: the events are added after the scene's own.
    let run = geosketch(&[
        "replay",
        "tests/recordings/layer/layer-000.jsonl",
        "--scene",
        "assets/scenes/lakes.json",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let scene: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(scene["events"].as_array().unwrap().len(), 6);
    assert_eq!(scene["events"][5]["kind"], "layer");
}

#[test]
fn replay_refuses_bad_recordings() {
    let bad = temp("bad.jsonl");
    std::fs::write(&bad, "{\"geosketch_recording\": 1, \"viewport\": [10, 10], \"view\": \"map\"}\n{\"t_ms\": 0, \"id\": 1}\n").unwrap();
    let out = temp("never.json");
    let e = failure(&[
        "replay",
        bad.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(e.contains("bad.jsonl") && e.contains("line 2"), "{e}");
    let e = failure(&[
        "replay",
        "tests/recordings/river/river-000.jsonl",
        "--out",
        "scene.txt",
    ]);
    assert!(e.contains(".json or .gsk"), "{e}");
    std::fs::write(
        &bad,
        "{\"geosketch_recording\": 1, \"viewport\": [10, 10], \"view\": \"sideways\"}\n",
    )
    .unwrap();
    let e = failure(&[
        "replay",
        bad.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(e.contains("sideways"), "{e}");
    assert!(!out.exists());
}

#[test]
fn export_draws_a_section_as_svg() {
    let out = temp("reverse.svg");
    let run = geosketch(&[
        "export",
        "assets/scenes/fault-reverse.json",
        "--out",
        out.to_str().unwrap(),
        "--section",
        "0,500,1000,500",
        "--exaggeration",
        "2",
    ]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let svg = std::fs::read_to_string(&out).unwrap();
    assert!(svg.starts_with("<?xml") && svg.trim_end().ends_with("</svg>"));
    // Three materials, each its own Inkscape layer, and the fault.
    assert_eq!(svg.matches("id=\"material-").count(), 3);
    assert!(svg.contains("id=\"faults\""));
    // A face of the block, flat colours, no legend.
    let face = temp("face.svg");
    let run = geosketch(&[
        "export",
        "assets/scenes/lakes.json",
        "--out",
        face.to_str().unwrap(),
        "--face",
        "south",
        "--no-patterns",
        "--no-legend",
    ]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let svg = std::fs::read_to_string(&face).unwrap();
    assert!(!svg.contains("<pattern") && !svg.contains("id=\"legend\""));
}

#[test]
fn export_refuses_bad_arguments() {
    let out = temp("bad.svg");
    let out = out.to_str().unwrap();
    let scene = "assets/scenes/lakes.json";
    for (args, expected) in [
        (vec!["export", scene, "--out", out], "--section"),
        (
            vec!["export", scene, "--out", out, "--section", "1,2,3"],
            "X0,Y0,X1,Y1",
        ),
        (
            vec!["export", scene, "--out", out, "--face", "top"],
            "--face",
        ),
        (
            vec!["export", scene, "--out", "x.png", "--face", "south"],
            ".svg (section figure), .asc",
        ),
        (
            vec!["export", scene, "--out", out, "--section", "5,5,5,5"],
            "section",
        ),
        (
            vec![
                "export",
                scene,
                "--out",
                out,
                "--face",
                "south",
                "--exaggeration",
                "0",
            ],
            "exaggeration",
        ),
    ] {
        let message = failure(&args);
        assert!(message.contains(expected), "{args:?}: {message}");
    }
    assert!(!Path::new(out).exists(), "nothing written");
}

/// An ESRI ASCII grid read with nothing of geosketch's: the header's keys and the values,
/// row by row from the north.
fn read_asc(text: &str) -> (std::collections::HashMap<String, f64>, Vec<Vec<f64>>) {
    let mut header = std::collections::HashMap::new();
    let mut rows = Vec::new();
    for line in text.lines() {
        let mut words = line.split_whitespace();
        let first = words.next().unwrap();
        if first.parse::<f64>().is_err() {
            header.insert(first.to_lowercase(), words.next().unwrap().parse().unwrap());
        } else {
            rows.push(
                line.split_whitespace()
                    .map(|w| w.parse().unwrap())
                    .collect(),
            );
        }
    }
    (header, rows)
}

#[test]
fn export_writes_grids_and_the_layer_table() {
    let scene = "assets/scenes/lakes.json";
    let inspected = json_of(&geosketch(&["inspect", scene]));
    let layers = inspected["layers"].as_array().unwrap();
    // The top surface: one value per column, the first row the north edge.
    let top = temp("top.asc");
    succeeds(&["export", scene, "--out", top.to_str().unwrap()]);
    let (header, rows) = read_asc(&std::fs::read_to_string(&top).unwrap());
    let loaded = geosketch_core::file::load_scene(&root().join(scene)).unwrap();
    let [nx, ny] = loaded.grid.columns;
    assert_eq!(header["ncols"], f64::from(nx));
    assert_eq!(header["nrows"], f64::from(ny));
    assert_eq!(header["cellsize"], loaded.grid.size_m[0] / f64::from(nx));
    assert_eq!(rows.len(), ny as usize);
    let model = geosketch_core::Model::new(loaded.clone()).unwrap();
    for (r, row) in rows.iter().enumerate() {
        assert_eq!(row.len(), nx as usize);
        let j = ny - 1 - r as u32;
        for (i, v) in row.iter().enumerate() {
            let want = f64::from(model.column(i as u32, j).last().unwrap().top);
            assert!((v - want).abs() < 1e-6, "({i}, {j}): {v} {want}");
        }
    }
    // Each layer's thickness grid adds up to the volume inspect gives it.
    let cell = header["cellsize"] * header["cellsize"];
    for layer in layers {
        let event = layer["event"].as_u64().unwrap().to_string();
        let grid = temp(&format!("thickness-{event}.asc"));
        let what = format!("thickness:{event}");
        succeeds(&[
            "export",
            scene,
            "--out",
            grid.to_str().unwrap(),
            "--grid",
            &what,
        ]);
        let (_, rows) = read_asc(&std::fs::read_to_string(&grid).unwrap());
        let volume: f64 = rows.iter().flatten().sum::<f64>() * cell;
        let want = layer["volume_m3"].as_f64().unwrap();
        assert!(
            (volume - want).abs() <= 1e-6 * want.max(1.0),
            "{event}: {volume} {want}"
        );
    }
    // The table: a header and one row per layer, the same numbers as inspect's.
    let csv = temp("layers.csv");
    succeeds(&["export", scene, "--out", csv.to_str().unwrap()]);
    let text = std::fs::read_to_string(&csv).unwrap();
    let lines: Vec<&str> = text.split("\r\n").filter(|l| !l.is_empty()).collect();
    assert_eq!(
        lines[0],
        "event,step,name,kind,role,material,color,volume_m3"
    );
    assert_eq!(lines.len(), layers.len() + 1);
    for (line, layer) in lines[1..].iter().zip(layers) {
        let fields: Vec<&str> = line.split(',').collect();
        assert_eq!(fields[0], layer["event"].to_string());
        assert_eq!(fields[5], layer["material"].as_str().unwrap());
        let volume: f64 = fields[7].parse().unwrap();
        assert_eq!(volume, layer["volume_m3"].as_f64().unwrap());
    }
    for (what, expected) in [("depth", "--grid expects"), ("thickness:99", "no event")] {
        let message = failure(&[
            "export",
            scene,
            "--out",
            top.to_str().unwrap(),
            "--grid",
            what,
        ]);
        assert!(message.contains(expected), "{what}: {message}");
    }
}

/// The model as meshes for 3D tools: glTF with one mesh per layer inspect lists, OBJ with its
/// materials beside it, TSurf horizons where the terrain lies, and bad cuts refused.
#[test]
fn export_writes_models_for_3d_tools() {
    let scene = "assets/scenes/valley.json";
    let layers = json_of(&geosketch(&["inspect", scene]))["layers"]
        .as_array()
        .unwrap()
        .len();
    let glb = temp("valley.glb");
    succeeds(&[
        "export",
        scene,
        "--out",
        glb.to_str().unwrap(),
        "--cut-x",
        "2400",
        "--exploded",
        "30",
    ]);
    let bytes = std::fs::read(&glb).unwrap();
    assert_eq!(&bytes[..4], b"glTF");
    let json_len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    let doc: Value = serde_json::from_slice(&bytes[20..20 + json_len]).unwrap();
    assert_eq!(doc["meshes"].as_array().unwrap().len(), layers);
    assert!(
        doc["images"].as_array().is_some_and(|i| !i.is_empty()),
        "patterns as textures"
    );
    let obj = temp("valley.obj");
    succeeds(&["export", scene, "--out", obj.to_str().unwrap()]);
    let text = std::fs::read_to_string(&obj).unwrap();
    assert!(text.contains("mtllib valley.mtl") && obj.with_extension("mtl").exists());
    assert_eq!(text.lines().filter(|l| l.starts_with("o ")).count(), layers);
    // The horizons lie where the elevation model does: map metres and elevations.
    let ts = temp("valley.ts");
    succeeds(&["export", scene, "--out", ts.to_str().unwrap()]);
    let text = std::fs::read_to_string(&ts).unwrap();
    let first = text.lines().find(|l| l.starts_with("VRTX")).unwrap();
    let xyz: Vec<f64> = first
        .split_whitespace()
        .skip(2)
        .map(|w| w.parse().unwrap())
        .collect();
    assert!((431_000.0..=435_800.0).contains(&xyz[0]), "{first}");
    assert!((5_120_000.0..=5_123_600.0).contains(&xyz[1]), "{first}");
    let message = failure(&[
        "export",
        scene,
        "--out",
        glb.to_str().unwrap(),
        "--cut-x",
        "NaN",
    ]);
    assert!(message.contains("not a number"), "{message}");
}

fn succeeds(args: &[&str]) -> String {
    let out = geosketch(args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stderr).unwrap()
}

#[test]
fn merge_joins_copies_edited_apart_with_every_edit() {
    let path = |name: &str| temp(name).to_str().unwrap().to_string();
    let (base, tablet, laptop) = (path("base.gsk"), path("tablet.gsk"), path("laptop.gsk"));
    succeeds(&["convert", "assets/scenes/lakes.json", &base]);
    // The tablet draws a river, the laptop a layer, each on its own copy of the base.
    succeeds(&[
        "replay",
        "tests/recordings/river/river-000.jsonl",
        "--scene",
        &base,
        "--out",
        &tablet,
    ]);
    succeeds(&[
        "replay",
        "tests/recordings/layer/layer-000.jsonl",
        "--scene",
        &base,
        "--out",
        &laptop,
    ]);
    let (one, other) = (path("merged-1.gsk"), path("merged-2.gsk"));
    let said = succeeds(&["merge", &tablet, &laptop, "--out", &one]);
    assert!(said.contains("7 events"), "{said}");
    succeeds(&["merge", &laptop, &tablet, "--out", &other]);
    // In either order, the same file; merging a copy in again changes nothing.
    assert_eq!(std::fs::read(&one).unwrap(), std::fs::read(&other).unwrap());
    succeeds(&["merge", &one, &tablet, &base, "--out", &other]);
    assert_eq!(std::fs::read(&one).unwrap(), std::fs::read(&other).unwrap());
    let json = path("merged.json");
    succeeds(&["convert", &one, &json]);
    let v: Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let kinds: Vec<&str> = v["events"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["kind"].as_str().unwrap())
        .collect();
    // The lakes' five events, then the river and the layer (in an order both agree on).
    assert_eq!(kinds.len(), 7, "{kinds:?}");
    assert!(
        kinds[5..].contains(&"river") && kinds[5..].contains(&"layer"),
        "{kinds:?}"
    );
    // JSON copies of one scene share its history: merged, they are the scene.
    succeeds(&[
        "merge",
        "assets/scenes/lakes.json",
        "assets/scenes/lakes.json",
        "--out",
        &json,
    ]);
    let a: Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let b: Value = serde_json::from_str(
        &std::fs::read_to_string(root().join("assets/scenes/lakes.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(a["events"], b["events"]);
    // Scenes that share nothing are joined, with a note.
    let said = succeeds(&["merge", &base, "assets/scenes/delta.json", "--out", &json]);
    assert!(said.contains("shares no history"), "{said}");
}

#[test]
fn merge_refuses_bad_input() {
    let out = temp("never.gsk");
    let out = out.to_str().unwrap();
    let said = failure(&["merge", "assets/scenes/lakes.json", "--out", out]);
    assert!(said.contains("2"), "{said}");
    let said = failure(&[
        "merge",
        "assets/scenes/lakes.json",
        "missing.gsk",
        "--out",
        out,
    ]);
    assert!(said.contains("missing.gsk"), "{said}");
    let said = failure(&[
        "merge",
        "assets/scenes/lakes.json",
        "assets/scenes/lakes.json",
        "--out",
        "merged.txt",
    ]);
    assert!(said.contains(".json or .gsk"), "{said}");
    // A damaged copy is refused, naming it, and nothing is written.
    let damaged = temp("damaged.gsk");
    succeeds(&[
        "convert",
        "assets/scenes/lakes.json",
        damaged.to_str().unwrap(),
    ]);
    let mut bytes = std::fs::read(&damaged).unwrap();
    let k = bytes.len() / 2;
    bytes[k] ^= 0x40;
    std::fs::write(&damaged, bytes).unwrap();
    let said = failure(&[
        "merge",
        "assets/scenes/lakes.json",
        damaged.to_str().unwrap(),
        "--out",
        out,
    ]);
    assert!(said.contains("damaged.gsk"), "{said}");
    assert!(!Path::new(out).exists());
}

/// A forked scene: each interpretation exports on its own by name; an unknown name says which
/// there are; JSON says what it leaves out.
#[test]
fn interpretations_export_by_name_and_json_says_it_keeps_one() {
    use geosketch_core::file::{load_mergeable, load_scene, save_mergeable};
    use geosketch_core::merge::ReplicaId;
    let scene = temp("forked.gsk");
    let run = geosketch(&[
        "convert",
        "assets/scenes/lakes.json",
        scene.to_str().unwrap(),
    ]);
    assert!(run.status.success());
    let mut copy = load_mergeable(&scene, ReplicaId(3)).unwrap();
    copy.fork("no lake").unwrap();
    let mut s = copy.scene().clone();
    s.remove_event(s.events.len() - 1);
    copy.commit(&s);
    save_mergeable(&scene, &copy).unwrap();
    let svg = |name: &str| -> String {
        let out = temp(&format!("{name}.svg"));
        let run = geosketch(&[
            "export",
            scene.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--face",
            "south",
            "--interpretation",
            name,
        ]);
        assert!(
            run.status.success(),
            "{}",
            String::from_utf8_lossy(&run.stderr)
        );
        std::fs::read_to_string(&out).unwrap()
    };
    let (main, fork) = (svg("Main"), svg("no lake"));
    assert_ne!(main, fork, "each interpretation draws its own layers");
    let said = failure(&[
        "export",
        scene.to_str().unwrap(),
        "--out",
        temp("x.svg").to_str().unwrap(),
        "--face",
        "south",
        "--interpretation",
        "no such",
    ]);
    assert!(said.contains("\"Main\", \"no lake\""), "{said}");
    let json = temp("forked.json");
    let run = geosketch(&["convert", scene.to_str().unwrap(), json.to_str().unwrap()]);
    let said = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{said}");
    assert!(said.contains("JSON keeps one"), "{said}");
    assert_eq!(load_scene(&json).unwrap(), *copy.scene());
}

/// One HTTP/1.1 request to `address`; the status line, the headers (lower-cased names) and the
/// body.
fn http(address: &str, request_line: &str) -> (String, Vec<(String, String)>, Vec<u8>) {
    use std::io::{Read as _, Write as _};
    let mut stream = std::net::TcpStream::connect(address).unwrap();
    write!(stream, "{request_line}\r\nHost: {address}\r\n\r\n").unwrap();
    let mut response = Vec::new();
    stream
        .read_to_end(&mut response)
        .unwrap_or_else(|e| panic!("{request_line}: {e}"));
    let split = response
        .windows(4)
        .position(|w| w == b"\r\n\r\n")
        .expect("a response head");
    let head = String::from_utf8(response[..split].to_vec()).unwrap();
    let mut lines = head.split("\r\n");
    let status = lines.next().unwrap().to_string();
    let headers = lines
        .filter_map(|l| l.split_once(": "))
        .map(|(k, v)| (k.to_ascii_lowercase(), v.to_string()))
        .collect();
    (status, headers, response[split + 4..].to_vec())
}

#[test]
fn web_serves_the_build_and_nothing_else() {
    use std::io::BufRead as _;
    let base = temp("web");
    let dist = base.join("dist");
    std::fs::create_dir_all(dist.join("icons")).unwrap();
    std::fs::write(dist.join("index.html"), "<!doctype html>geosketch").unwrap();
    std::fs::write(dist.join("geosketch_web_bg.wasm"), b"\0asm\x01\0\0\0").unwrap();
    std::fs::write(dist.join("geosketch_web.js"), "export default 1;").unwrap();
    std::fs::write(base.join("secret.txt"), "not for browsers").unwrap();
    #[cfg(unix)]
    std::os::unix::fs::symlink(base.join("secret.txt"), dist.join("link.txt")).unwrap();

    let mut server = Command::new(env!("CARGO_BIN_EXE_geosketch"))
        .args(["web", "--listen", "127.0.0.1:0", "--dir"])
        .arg(&dist)
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut first = String::new();
    std::io::BufReader::new(server.stdout.take().unwrap())
        .read_line(&mut first)
        .unwrap();
    let address = first
        .split("http://")
        .nth(1)
        .and_then(|rest| rest.split('/').next())
        .unwrap_or_else(|| panic!("no address in {first:?}"))
        .to_string();
    let header = |headers: &[(String, String)], name: &str| {
        headers
            .iter()
            .find(|(k, _)| k == name)
            .map(|(_, v)| v.clone())
            .unwrap_or_default()
    };

    let (status, headers, body) = http(&address, "GET / HTTP/1.1");
    assert_eq!(status, "HTTP/1.1 200 OK");
    assert!(header(&headers, "content-type").starts_with("text/html"));
    assert_eq!(body, b"<!doctype html>geosketch");
    let (status, headers, body) = http(&address, "GET /geosketch_web_bg.wasm HTTP/1.1");
    assert_eq!(status, "HTTP/1.1 200 OK");
    assert_eq!(header(&headers, "content-type"), "application/wasm");
    assert_eq!(header(&headers, "content-length"), body.len().to_string());
    let (_, headers, _) = http(&address, "GET /geosketch_web.js?v=1 HTTP/1.1");
    assert!(header(&headers, "content-type").starts_with("text/javascript"));
    let (status, headers, body) = http(&address, "HEAD /index.html HTTP/1.1");
    assert_eq!(status, "HTTP/1.1 200 OK");
    assert_eq!(header(&headers, "content-length"), "24");
    assert!(body.is_empty());

    // No listing, nothing outside the build, no writes.
    for (request, expected) in [
        ("GET /icons/ HTTP/1.1", "HTTP/1.1 404 Not Found"),
        ("GET /icons HTTP/1.1", "HTTP/1.1 404 Not Found"),
        ("GET /missing.js HTTP/1.1", "HTTP/1.1 404 Not Found"),
        ("GET /link.txt HTTP/1.1", "HTTP/1.1 404 Not Found"),
        ("GET /../secret.txt HTTP/1.1", "HTTP/1.1 400 Bad Request"),
        (
            "GET /%2e%2e/secret.txt HTTP/1.1",
            "HTTP/1.1 400 Bad Request",
        ),
        (
            "GET /icons/..%2f..%2fsecret.txt HTTP/1.1",
            "HTTP/1.1 400 Bad Request",
        ),
        (
            "PUT /index.html HTTP/1.1",
            "HTTP/1.1 405 Method Not Allowed",
        ),
    ] {
        let (status, _, body) = http(&address, request);
        assert_eq!(status, expected, "{request}");
        assert!(!String::from_utf8_lossy(&body).contains("not for browsers"));
    }
    server.kill().unwrap();
    let _ = server.wait();

    // Without a build there is nothing to serve, and it says how to make one.
    let empty = base.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let out = geosketch(&[
        "web",
        "--listen",
        "127.0.0.1:0",
        "--dir",
        empty.to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("./web/build"));
}

/// An elevation model imported and its top surface exported is the model again (the columns
/// are its cells: exactly, to the f32 the model keeps), where it lay; through a .gsk, which
/// holds it, and through JSON, which names it beside the scene. A GeoTIFF reads as its ASCII
/// grid does. Damaged models are refused with a sentence.
#[test]
fn an_imported_elevation_model_exports_as_itself() {
    let dem = "assets/scenes/valley.asc";
    let (header, rows) = read_asc(&std::fs::read_to_string(root().join(dem)).unwrap());
    let dir = temp("dem");
    std::fs::create_dir_all(&dir).unwrap();
    let tif = dir.join("valley.tif");
    let read = geosketch_core::interchange::dem::read_dem(
        "valley.asc",
        &std::fs::read(root().join(dem)).unwrap(),
    )
    .unwrap();
    let bytes = geosketch_core::interchange::geotiff::write(&read.elevations).unwrap();
    std::fs::write(&tif, bytes).unwrap();
    for (input, scene) in [
        (root().join(dem), dir.join("valley.gsk")),
        (tif.clone(), dir.join("valley.json")),
    ] {
        let out = geosketch(&[
            "import-dem",
            input.to_str().unwrap(),
            "--out",
            scene.to_str().unwrap(),
            "--columns",
            "160",
            "--datum",
            "-100",
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let said = String::from_utf8_lossy(&out.stderr);
        assert!(said.contains("160 x 120 columns"), "{said}");
        let top = dir.join("top.asc");
        succeeds(&[
            "export",
            scene.to_str().unwrap(),
            "--out",
            top.to_str().unwrap(),
        ]);
        let (h, back) = read_asc(&std::fs::read_to_string(&top).unwrap());
        for key in ["ncols", "nrows", "xllcorner", "yllcorner", "cellsize"] {
            assert_eq!(h[key], header[key], "{key}");
        }
        let worst = rows
            .iter()
            .flatten()
            .zip(back.iter().flatten())
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(worst < 1e-3, "{}: off by {worst} m", input.display());
    }
    // The JSON names its elevation model, written beside it.
    assert!(dir.join("valley.tif").exists());
    let text = std::fs::read_to_string(dir.join("valley.json")).unwrap();
    assert!(text.contains("\"dem\": \"valley.tif\""), "{text}");
    // Damaged models: a clear message, exit status 1.
    let cut = dir.join("cut.asc");
    let full = std::fs::read_to_string(root().join(dem)).unwrap();
    std::fs::write(&cut, &full[..full.len() / 2]).unwrap();
    let e = failure(&[
        "import-dem",
        cut.to_str().unwrap(),
        "--out",
        dir.join("x.json").to_str().unwrap(),
    ]);
    assert!(e.contains("the file ends after"), "{e}");
    let nan = dir.join("nan.asc");
    std::fs::write(
        &nan,
        "ncols 2\nnrows 1\nxllcorner 0\nyllcorner 0\ncellsize 10\n1 NaN\n",
    )
    .unwrap();
    let e = failure(&[
        "import-dem",
        nan.to_str().unwrap(),
        "--out",
        dir.join("x.json").to_str().unwrap(),
    ]);
    assert!(e.contains("not a finite value"), "{e}");
    let png = dir.join("photo.png");
    std::fs::write(&png, b"\x89PNG\r\n\x1a\n").unwrap();
    let e = failure(&[
        "import-dem",
        png.to_str().unwrap(),
        "--out",
        dir.join("x.json").to_str().unwrap(),
    ]);
    assert!(e.contains("neither an ESRI ASCII grid"), "{e}");
    assert!(!dir.join("x.json").exists());
}
