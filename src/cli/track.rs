//! `dexmanip track`: the AprilTag rig — tags, poses and the hand state from image files
//! (`track`), synthetic frames with their ground truth (`track render`), and rig calibration from
//! a tag board on the palm (`track calibrate-rig`). See `docs/tracking.md`.

use std::path::{Path, PathBuf};

use nalgebra::Isometry3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde_json::{Value, json};
use tag_tracker::render::{PlacedTag, RenderSettings, render_rig, truth};
use tag_tracker::synthetic::{model_o_rig, random_hand_scene};
use tag_tracker::{
    Board, Detector, FrameSource, HandMarkers, ImageDirSource, Rig, RigFrame, RigTracker, TagError,
    TrackConfig, calibrate_rig, hand_state,
};

use super::CliError;
use crate::output::write_atomically;

/// Arguments of `dexmanip track`.
#[derive(Debug, clap::Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct Args {
    /// `render` or `calibrate-rig`; without one, tracks image files.
    #[command(subcommand)]
    pub command: Option<TrackCommand>,
    /// The rig file (YAML or JSON): cameras, intrinsics files, extrinsics, tag sizes.
    #[arg(long)]
    pub rig: Option<PathBuf>,
    /// A directory with one sub-directory of frames (PNG, PGM, JPEG) per camera, named as in the rig.
    #[arg(long)]
    pub images: Option<PathBuf>,
    /// The hand-markers file (finger and object tags, marker → contact transforms); default: the
    /// Model O's (docs/tracking.md).
    #[arg(long)]
    pub markers: Option<PathBuf>,
    /// Cameras that must see a tag for its pose to count.
    #[arg(long, default_value_t = 1)]
    pub min_cameras: usize,
    /// The largest accepted reprojection RMS, px.
    #[arg(long, default_value_t = 1.5)]
    pub max_rms: f64,
    /// Frames per second of the image files (timestamps are k / rate).
    #[arg(long, default_value_t = 30.0)]
    pub rate: f64,
    /// Also search every camera's whole image every N frames, to find tags never seen since
    /// the start (0: never; tags seen once and lost are swept for anyway, docs/tracking.md).
    #[arg(long, default_value_t = 0)]
    pub full_search_every: u32,
    /// Print one JSON document instead of text.
    #[arg(long)]
    pub json: bool,
}

/// `dexmanip track` subcommands.
#[derive(Debug, clap::Subcommand)]
pub enum TrackCommand {
    /// Synthetic frames of a scene (or of random hand poses) with their ground truth (truth.json).
    Render(RenderArgs),
    /// Each camera's extrinsics from a tag board fixed at a known pose on the palm; writes the rig.
    CalibrateRig(CalibrateArgs),
}

/// Arguments of `dexmanip track render`.
#[derive(Debug, clap::Args)]
pub struct RenderArgs {
    /// The rig file; default: the simulated four-camera rig (1280×720, f = 900 px, 40 cm above
    /// the palm), written to OUT/rig.yaml.
    #[arg(long)]
    pub rig: Option<PathBuf>,
    /// The scene file (JSON or YAML): `{"frames": [{"tags": [{"id", "size"?, "pose":
    /// {"translation", "quaternion_wxyz"}}]}], "settings"?: {...}}`; default: random hand poses.
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// Random hand poses to render when no scene is given.
    #[arg(long, default_value_t = 5)]
    pub frames: usize,
    /// The seed of the noise and of the random poses.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Frames without blur or noise.
    #[arg(long)]
    pub clean: bool,
    /// The output directory (one sub-directory per camera, truth.json). It must not hold an
    /// earlier rendering (a truth.json, or frames in a camera's sub-directory) unless
    /// `--overwrite` is given.
    #[arg(long)]
    pub out: PathBuf,
    /// Replace an earlier rendering in `--out`: its frame files (`CAMERA/frame_*.png`) and
    /// truth.json are removed first, so no stale frame is left for `track` to read.
    #[arg(long)]
    pub overwrite: bool,
}

/// Arguments of `dexmanip track calibrate-rig`.
#[derive(Debug, clap::Args)]
pub struct CalibrateArgs {
    /// The rig file with the cameras and their intrinsics (extrinsics are replaced).
    #[arg(long)]
    pub rig: PathBuf,
    /// The board file: the calibration tags and their poses on the palm.
    #[arg(long)]
    pub board: PathBuf,
    /// Frames of the board, one sub-directory per camera (several frames pool their corners).
    #[arg(long)]
    pub images: PathBuf,
    /// The largest accepted reprojection RMS, px.
    #[arg(long, default_value_t = 1.0)]
    pub max_rms: f64,
    /// Where to write the calibrated rig (YAML, or JSON by extension).
    #[arg(long)]
    pub out: PathBuf,
}

/// Errors from the tracker's inputs are the user's (exit 2); others are failures while running.
fn tag_err(e: TagError) -> CliError {
    match e {
        TagError::Io { .. }
        | TagError::Image { .. }
        | TagError::ImageSize { .. }
        | TagError::FrameSize { .. }
        | TagError::FrameCount { .. }
        | TagError::CameraFrames { .. }
        | TagError::Parse { .. }
        | TagError::Field { .. }
        | TagError::Intrinsics { .. }
        | TagError::DuplicateTag { .. }
        | TagError::TagSize { .. }
        | TagError::UnknownTag { .. }
        | TagError::Parameter { .. }
        | TagError::Calibration { .. } => CliError::BadInput(e.to_string()),
        other => CliError::Failed(other.to_string()),
    }
}

/// Runs `dexmanip track`.
///
/// # Errors
/// [`CliError::BadInput`] (exit 2) for a bad rig, intrinsics, markers or scene file, an
/// undecodable image or a frame of the wrong size; [`CliError::Failed`] for a failure to write.
pub fn run(args: &Args) -> Result<(), CliError> {
    match &args.command {
        Some(TrackCommand::Render(r)) => return render(r),
        Some(TrackCommand::CalibrateRig(c)) => return calibrate(c),
        None => {}
    }
    let need = |o: &Option<PathBuf>, flag: &str| {
        o.clone().ok_or_else(|| {
            CliError::BadInput(format!(
                "dexmanip track needs {flag} (or a subcommand: render, calibrate-rig)"
            ))
        })
    };
    let rig_path = need(&args.rig, "--rig")?;
    let images = need(&args.images, "--images")?;
    let rig = Rig::load(&rig_path).map_err(tag_err)?;
    let markers = match &args.markers {
        Some(p) => HandMarkers::load(p).map_err(tag_err)?,
        None => HandMarkers::model_o(),
    };
    let config = TrackConfig {
        min_cameras: args.min_cameras,
        max_rms_px: args.max_rms,
        full_search_every: args.full_search_every,
        ..TrackConfig::default()
    };
    let mut source = ImageDirSource::open(&images, &rig, args.rate).map_err(tag_err)?;
    let names: Vec<String> = rig.cameras().iter().map(|c| c.name.clone()).collect();
    let mut tracker = RigTracker::new(rig, config).map_err(tag_err)?;
    let mut frames = Vec::new();
    let mut k = 0usize;
    while let Some(frame) = source.next_frame().map_err(tag_err)? {
        let report = tracker.process(&frame).map_err(tag_err)?;
        let state = hand_state(&markers, &report);
        let tags: Vec<Value> = report
            .tags
            .values()
            .map(|t| {
                let q = t.tag_to_palm.rotation.quaternion();
                json!({"id": t.id, "translation": t.tag_to_palm.translation.vector.as_slice(),
                    "quaternion_wxyz": [q.w, q.i, q.j, q.k], "rms_px": t.rms_px,
                    "cameras": t.cameras.iter().map(|&c| names[c].clone()).collect::<Vec<_>>()})
            })
            .collect();
        let rejected: Vec<Value> = report
            .rejected
            .values()
            .map(|r| json!(r.to_string()))
            .collect();
        let hand = match &state {
            Ok(s) => {
                let q = s.grasp.rotation();
                let pq = s.pom.rotation.quaternion();
                json!({"contacts": s.contacts.map(|p| [p.x, p.y, p.z]), "triangle": s.triangle.sides(),
                    "grasp_frame": {"origin": s.grasp.origin().coords.as_slice(), "quaternion_wxyz": [q.w, q.i, q.j, q.k]},
                    "pom": {"translation": s.pom.translation.vector.as_slice(), "quaternion_wxyz": [pq.w, pq.i, pq.j, pq.k]}})
            }
            Err(e) => json!({"failure": e.to_string()}),
        };
        if !args.json {
            println!("frame {k}  t = {:.3} s", report.timestamp);
            for t in report.tags.values() {
                let p = t.tag_to_palm.translation.vector * 1e3;
                println!(
                    "  tag {:>3}  ({:+8.2}, {:+8.2}, {:+8.2}) mm  RMS {:.3} px  cameras {}",
                    t.id,
                    p.x,
                    p.y,
                    p.z,
                    t.rms_px,
                    t.cameras
                        .iter()
                        .map(|&c| names[c].as_str())
                        .collect::<Vec<_>>()
                        .join(",")
                );
            }
            for r in report.rejected.values() {
                println!("  rejected: {r}");
            }
            match &state {
                Ok(s) => {
                    let sides = s.triangle.sides().map(|x| x * 1e3);
                    let o = s.grasp.origin() * 1e3;
                    let m = s.pom.translation.vector * 1e3;
                    println!(
                        "  T = ({:.2}, {:.2}, {:.2}) mm",
                        sides[0], sides[1], sides[2]
                    );
                    println!(
                        "  X origin ({:+.2}, {:+.2}, {:+.2}) mm, z axis {:+.4?}",
                        o.x,
                        o.y,
                        o.z,
                        s.grasp.z_axis().as_slice()
                    );
                    println!("  POM ({:+.2}, {:+.2}, {:+.2}) mm", m.x, m.y, m.z);
                }
                Err(e) => println!("  hand state: {e}"),
            }
        }
        frames.push(json!({"frame": k, "timestamp": report.timestamp, "tags": tags, "rejected": rejected, "hand": hand}));
        k += 1;
    }
    if args.json {
        let text = serde_json::to_string_pretty(&json!({ "frames": frames }))
            .map_err(|e| CliError::Failed(e.to_string()))?;
        println!("{text}");
    }
    Ok(())
}

/// The simulated four-camera rig of docs/tracking.md.
fn default_rig() -> Result<Rig, CliError> {
    model_o_rig().map_err(tag_err)
}

fn scene_frames(
    path: &Path,
    rig: &Rig,
) -> Result<(Vec<Vec<PlacedTag>>, Option<RenderSettings>), CliError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| CliError::BadInput(format!("{}: {e}", path.display())))?;
    let v: Value = if path.extension().is_some_and(|e| e == "json")
        || text.trim_start().starts_with('{')
    {
        serde_json::from_str(&text)
            .map_err(|e| CliError::BadInput(format!("{}: not valid JSON: {e}", path.display())))?
    } else {
        return Err(CliError::BadInput(format!(
            "{}: a scene file is JSON",
            path.display()
        )));
    };
    let bad = |field: String, reason: &str| {
        CliError::BadInput(format!("{}: field `{field}`: {reason}", path.display()))
    };
    let settings = match v.get("settings") {
        Some(s) => Some(
            serde_json::from_value(s.clone())
                .map_err(|e| bad("settings".into(), &e.to_string()))?,
        ),
        None => None,
    };
    let frames = v
        .get("frames")
        .and_then(Value::as_array)
        .ok_or_else(|| bad("frames".into(), "missing or not a list"))?;
    let mut out = Vec::new();
    for (k, f) in frames.iter().enumerate() {
        let tags = f
            .get("tags")
            .and_then(Value::as_array)
            .ok_or_else(|| bad(format!("frames[{k}].tags"), "missing or not a list"))?;
        let mut placed = Vec::new();
        for (i, t) in tags.iter().enumerate() {
            let at = format!("frames[{k}].tags[{i}]");
            let id = t
                .get("id")
                .and_then(Value::as_u64)
                .ok_or_else(|| bad(format!("{at}.id"), "missing or not an integer"))?
                as u32;
            rig.family()
                .check(id)
                .map_err(|e| bad(format!("{at}.id"), &e.to_string()))?;
            let size = match t.get("size") {
                Some(s) => s
                    .as_f64()
                    .ok_or_else(|| bad(format!("{at}.size"), "not a number"))?,
                None => rig
                    .tags()
                    .get(id)
                    .ok_or_else(|| bad(format!("{at}.size"), "missing and the rig gives none"))?,
            };
            if !(size.is_finite() && size > 0.0) {
                return Err(bad(format!("{at}.size"), "not a positive length"));
            }
            let pose = t
                .get("pose")
                .ok_or_else(|| bad(format!("{at}.pose"), "missing"))?;
            let num3 = |k: &str, n: usize| -> Result<Vec<f64>, CliError> {
                let a = pose
                    .get(k)
                    .and_then(Value::as_array)
                    .ok_or_else(|| bad(format!("{at}.pose.{k}"), "missing or not a list"))?;
                let xs: Option<Vec<f64>> = a.iter().map(Value::as_f64).collect();
                xs.filter(|x| x.len() == n)
                    .ok_or_else(|| bad(format!("{at}.pose.{k}"), &format!("expected {n} numbers")))
            };
            let tr = num3("translation", 3)?;
            let q = num3("quaternion_wxyz", 4)?;
            let quat = nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]);
            if !(quat.norm() > 0.5 && quat.norm() < 2.0) {
                return Err(bad(
                    format!("{at}.pose.quaternion_wxyz"),
                    "not a unit quaternion",
                ));
            }
            if placed.iter().any(|p: &PlacedTag| p.id == id) {
                return Err(CliError::BadInput(format!(
                    "{}: tag {id} listed twice in frames[{k}]",
                    path.display()
                )));
            }
            placed.push(PlacedTag {
                id,
                size,
                pose: Isometry3::from_parts(
                    nalgebra::Translation3::new(tr[0], tr[1], tr[2]),
                    nalgebra::UnitQuaternion::from_quaternion(quat),
                ),
            });
        }
        out.push(placed);
    }
    Ok((out, settings))
}

fn render(args: &RenderArgs) -> Result<(), CliError> {
    let (rig, write_rig) = match &args.rig {
        Some(p) => (Rig::load(p).map_err(tag_err)?, false),
        None => (default_rig()?, true),
    };
    let (scenes, settings) = match &args.scene {
        Some(p) => scene_frames(p, &rig)?,
        None => {
            if args.frames == 0 || args.frames > 100_000 {
                return Err(CliError::BadInput(format!(
                    "--frames {} is not in 1..=100000",
                    args.frames
                )));
            }
            let markers = HandMarkers::model_o();
            let mut rng = ChaCha8Rng::seed_from_u64(args.seed);
            (
                (0..args.frames)
                    .map(|_| random_hand_scene(&markers, &mut rng).tags)
                    .collect(),
                None,
            )
        }
    };
    let settings = settings.unwrap_or(if args.clean {
        RenderSettings::default()
    } else {
        RenderSettings::realistic()
    });
    let fail = |e: std::io::Error, p: &Path| CliError::Failed(format!("{}: {e}", p.display()));
    check_render_out(args, &rig)?;
    // The settings and the first frame's tags are checked by drawing it before anything is
    // written (every scene tag's ID and size were checked when the scene was read).
    let mut first = match scenes.first() {
        Some(tags) => Some(render_rig(&rig, tags, &settings, args.seed, 0).map_err(tag_err)?),
        None => None,
    };
    if args.overwrite {
        remove_rendering(&args.out, &rig)?;
    }
    for c in rig.cameras() {
        let d = args.out.join(&c.name);
        std::fs::create_dir_all(&d).map_err(|e| fail(e, &d))?;
    }
    let mut truth_frames = Vec::new();
    for (k, tags) in scenes.iter().enumerate() {
        let images = match first.take() {
            Some(images) => images,
            None => render_rig(&rig, tags, &settings, args.seed, k as u64).map_err(tag_err)?,
        };
        let mut cams = serde_json::Map::new();
        for (c, im) in rig.cameras().iter().zip(&images) {
            let p = args.out.join(&c.name).join(format!("frame_{k:06}.png"));
            write_atomically(&p, &im.to_png())?;
            cams.insert(
                c.name.clone(),
                serde_json::to_value(truth(&c.model, &c.camera_to_palm, tags)).unwrap_or_default(),
            );
        }
        truth_frames.push(json!({"frame": k, "tags": tags, "cameras": cams}));
    }
    let truth_doc = json!({"seed": args.seed, "settings": settings, "frames": truth_frames});
    write_atomically(
        &args.out.join("truth.json"),
        serde_json::to_string_pretty(&truth_doc)
            .unwrap_or_default()
            .as_bytes(),
    )?;
    if write_rig {
        let p = args.out.join("rig.yaml");
        rig.save(&p).map_err(|e| CliError::Failed(e.to_string()))?;
    }
    println!(
        "wrote {} rig frame(s) of {} camera(s) and truth.json to {}",
        scenes.len(),
        rig.cameras().len(),
        args.out.display()
    );
    Ok(())
}

/// Whether `file` is a frame file that `track render` writes (`frame_NNNNNN.png`).
fn is_rendered_frame(file: &Path) -> bool {
    file.file_name()
        .and_then(|n| n.to_str())
        .is_some_and(|n| n.starts_with("frame_") && n.ends_with(".png"))
}

/// `--out` of `track render`: a directory (or a path to create), holding no earlier rendering
/// unless `--overwrite`, and able to take new files.
fn check_render_out(args: &RenderArgs, rig: &Rig) -> Result<(), CliError> {
    let out = &args.out;
    let bad = |reason: String| CliError::BadInput(format!("--out {}: {reason}", out.display()));
    if out.exists() && !out.is_dir() {
        return Err(bad("is a file; expected a directory".into()));
    }
    if !out.exists() {
        // Its parent must be a usable directory (created with it otherwise).
        let parent = out.parent().filter(|p| !p.as_os_str().is_empty());
        if let Some(p) = parent
            && p.exists()
            && !p.is_dir()
        {
            return Err(bad(format!("{} is not a directory", p.display())));
        }
        return Ok(());
    }
    if args.overwrite {
        return Ok(());
    }
    let mut earlier = Vec::new();
    if out.join("truth.json").exists() {
        earlier.push("truth.json".to_owned());
    }
    for c in rig.cameras() {
        let d = out.join(&c.name);
        let n = std::fs::read_dir(&d)
            .map(|it| {
                it.filter_map(|e| e.ok())
                    .filter(|e| is_rendered_frame(&e.path()))
                    .count()
            })
            .unwrap_or(0);
        if n > 0 {
            earlier.push(format!("{n} frame(s) in {}/", c.name));
        }
    }
    if earlier.is_empty() {
        return Ok(());
    }
    Err(bad(format!(
        "holds an earlier rendering ({}); choose an empty directory or pass --overwrite to replace it",
        earlier.join(", ")
    )))
}

/// Removes an earlier rendering from `out` (`--overwrite`): the frame files of the rig's
/// cameras and truth.json, nothing else.
fn remove_rendering(out: &Path, rig: &Rig) -> Result<(), CliError> {
    let fail = |e: std::io::Error, p: &Path| CliError::Failed(format!("{}: {e}", p.display()));
    let truth = out.join("truth.json");
    if truth.exists() {
        std::fs::remove_file(&truth).map_err(|e| fail(e, &truth))?;
    }
    for c in rig.cameras() {
        let d = out.join(&c.name);
        let Ok(it) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in it.filter_map(|e| e.ok()) {
            let p = e.path();
            if is_rendered_frame(&p) {
                std::fs::remove_file(&p).map_err(|e| fail(e, &p))?;
            }
        }
    }
    Ok(())
}

fn calibrate(args: &CalibrateArgs) -> Result<(), CliError> {
    // Before the fit: the output may not be the rig or the board it reads, and its directory
    // must take a new file.
    crate::output::check_outputs(
        &[
            ("--rig", args.rig.as_path()),
            ("--board", args.board.as_path()),
        ],
        &[("--out", args.out.as_path())],
    )?;
    let mut rig = Rig::load(&args.rig).map_err(tag_err)?;
    let board = Board::load(&args.board).map_err(tag_err)?;
    let mut source = ImageDirSource::open(&args.images, &rig, 30.0).map_err(tag_err)?;
    let mut frames: Vec<RigFrame> = Vec::new();
    while let Some(f) = source.next_frame().map_err(tag_err)? {
        frames.push(f);
    }
    if frames.is_empty() {
        return Err(CliError::BadInput(format!(
            "no frames under {}",
            args.images.display()
        )));
    }
    let mut det =
        Detector::new(rig.family(), tag_tracker::DetectorConfig::default()).map_err(tag_err)?;
    let cal = calibrate_rig(&mut rig, &board, &frames, &mut det, args.max_rms).map_err(tag_err)?;
    for c in &cal {
        let t = c.camera_to_palm.translation.vector * 1e3;
        println!(
            "{}: camera at ({:+.1}, {:+.1}, {:+.1}) mm in the palm frame, RMS {:.3} px over {} corners",
            c.camera, t.x, t.y, t.z, c.rms_px, c.corners
        );
    }
    // Intrinsics files stay where they were: name them relative to the output's directory.
    let rig_dir = args.rig.parent().unwrap_or(Path::new("."));
    let out_dir = args.out.parent().unwrap_or(Path::new("."));
    if rig_dir != out_dir {
        for c in rig.cameras_mut() {
            if let Some(f) = &c.intrinsics_file {
                c.intrinsics_file =
                    Some(std::path::absolute(rig_dir.join(f)).unwrap_or_else(|_| rig_dir.join(f)));
            }
        }
    }
    rig.save(&args.out)
        .map_err(|e| CliError::Failed(e.to_string()))?;
    println!("wrote {}", args.out.display());
    Ok(())
}
