//! The `wireplan` command line: flags to configuration, one library call per command,
//! and the exit code. Holds no planning logic.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::{Args, Parser, Subcommand};
use glam::DMat3;
use serde_json::json;

use wireplan::io::{self, Format, ReadLimits};
use wireplan::{place, PlaceOptions, Printer, UpAxis, WireMesh};

/// The mesh planned when `wireplan plan` gets no input: a pure-quad Stanford bunny
/// (Instant Meshes remesh; Stanford 3D Scanning Repository, research use with
/// acknowledgement; see tests/data/meshes/LICENSES.md).
const BUNDLED_MESH: &[u8] = include_bytes!("../tests/data/meshes/bunny_quad_im60.obj");
const BUNDLED_NAME: &str = "bundled:bunny_quad_im60.obj";

#[derive(Parser)]
#[command(name = "wireplan", version, about = "Plan wireframe prints for 5-axis printers", long_about = LONG_ABOUT)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

const LONG_ABOUT: &str = "\
wireplan plans wireframe prints for a 5-axis (5DOF) printer: every mesh edge becomes one \
straight strand in mid-air, ordered so that each is supported and the nozzle never hits \
what is already printed (Wu et al., SIGGRAPH 2016).

Typical use:
  wireplan info model.obj --height 80          what was read, after placement
  wireplan plan model.obj --height 80 -o plan.json
  wireplan check plan.json                     re-simulate a plan independently
  wireplan printer --default > my.toml         a profile to edit, then --printer my.toml";

#[derive(Subcommand)]
enum Command {
    /// Print what was read from a mesh file: counts, faces by arity, components, size.
    Info {
        #[command(flatten)]
        input: InputArgs,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Plan a print. With no FILE, plans a bundled quad bunny and writes into ./out/.
    Plan {
        #[command(flatten)]
        input: InputArgs,
        /// Where to write the schedule JSON (default: out/<name>.plan.json).
        #[arg(short, long)]
        output: Option<PathBuf>,
    },
    /// Re-simulate a plan independently: every edge once, support, orientation and
    /// exact collisions. Exit 0 when valid, 1 with violations, 2 on unreadable input.
    Check {
        /// The schedule JSON (wireplan-schedule version 1).
        plan: PathBuf,
        /// Print the report as JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Print a printer profile (TOML).
    Printer {
        /// Print the built-in default profile.
        #[arg(long)]
        default: bool,
        /// Validate and print this profile instead.
        #[arg(long, value_name = "FILE", conflicts_with = "default")]
        check: Option<PathBuf>,
    },
}

#[derive(Args, Clone)]
struct InputArgs {
    /// Mesh file: .obj, .gltf/.glb, .3mf, .stl or a spatial-extrusion frame .json.
    file: Option<PathBuf>,
    /// Which axis of the file points up (+x, -x, +y, -y, +z, -z). Default: +y for OBJ and
    /// glTF, +z for 3MF, STL and frame JSON.
    #[arg(long, value_name = "AXIS", allow_hyphen_values = true)]
    up: Option<UpAxis>,
    /// Scale the model uniformly so it is this tall, mm. Default: keep the file's units
    /// (glTF metres and 3MF units converted to mm). The bundled mesh defaults to 80.
    #[arg(long, value_name = "MM")]
    height: Option<f64>,
    /// Printer profile (TOML). Default: the built-in profile (`wireplan printer --default`).
    #[arg(long, value_name = "FILE")]
    printer: Option<PathBuf>,
    /// No progress bars or summaries on stderr.
    #[arg(short, long)]
    quiet: bool,
    /// Refuse input files larger than this, MiB.
    #[arg(long, value_name = "MIB", default_value_t = 512)]
    max_file_mb: u64,
    /// Refuse meshes with more vertices than this.
    #[arg(long, value_name = "N", default_value_t = 5_000_000)]
    max_vertices: usize,
}

/// A mesh read, validated and placed, with where it came from.
struct Loaded {
    name: String,
    format: Format,
    mesh: WireMesh,
    placement: wireplan::Placement,
    printer: Printer,
    warnings: Vec<wireplan::Warning>,
}

fn load(input: &InputArgs) -> Result<Loaded> {
    let printer = match &input.printer {
        Some(p) => {
            let text = std::fs::read_to_string(p).with_context(|| format!("cannot read printer profile {}", p.display()))?;
            Printer::from_toml(&text).with_context(|| format!("printer profile {}", p.display()))?
        }
        None => Printer::default(),
    };
    let limits = ReadLimits { max_file_bytes: input.max_file_mb << 20, max_vertices: input.max_vertices, ..ReadLimits::default() };
    let (name, raw, format, default_height) = match &input.file {
        Some(path) => {
            let (raw, format) = io::read_mesh(path, &limits)?;
            (path.display().to_string(), raw, format, None)
        }
        None => {
            let (raw, format) = io::read_mesh_bytes(BUNDLED_MESH, Path::new(BUNDLED_NAME), &limits)?;
            (BUNDLED_NAME.to_string(), raw, format, Some(80.0))
        }
    };
    let unit_mm = raw.unit_mm.unwrap_or(1.0);
    let (mesh, warnings) = WireMesh::try_new(raw).with_context(|| format!("{name}: invalid mesh"))?;
    let opts = PlaceOptions {
        up: input.up.unwrap_or(format.default_up()),
        extra_rotation: DMat3::IDENTITY,
        unit_mm,
        height_mm: input.height.or(default_height),
    };
    let (mesh, placement) = place(&mesh, &opts).with_context(|| format!("{name}: cannot place the model"))?;
    Ok(Loaded { name, format, mesh, placement, printer, warnings })
}

fn info(input: &InputArgs, as_json: bool) -> Result<()> {
    let l = load(input)?;
    let m = &l.mesh;
    let (tri, quad, other) = m.face_arity();
    let (lo, hi) = m.bbox();
    let plat = wireplan::place::platform_vertices(m, l.printer.platform_tolerance_mm);
    let report = json!({
        "file": l.name,
        "format": l.format.name(),
        "vertices": m.vertices().len(),
        "edges": m.edges().len(),
        "faces": m.faces().len(),
        "faces_by_arity": { "triangles": tri, "quads": quad, "larger": other },
        "components": m.components().len(),
        "boundary_edges": m.boundary_edges().len(),
        "non_manifold_edges": m.non_manifold_edges().len(),
        "free_edges": m.free_edges().len(),
        "platform_vertices": plat.iter().filter(|p| **p).count(),
        "bbox_mm": { "min": lo.to_array(), "max": hi.to_array() },
        "placement": l.placement,
        "warnings": l.warnings,
    });
    if as_json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!("{} ({})", l.name, l.format.name());
        println!("  vertices            {}", m.vertices().len());
        println!("  edges               {}", m.edges().len());
        println!("  faces               {} ({tri} triangles, {quad} quads, {other} larger)", m.faces().len());
        println!("  components          {}", m.components().len());
        println!("  boundary edges      {}", m.boundary_edges().len());
        println!("  non-manifold edges  {}", m.non_manifold_edges().len());
        println!("  free edges          {}", m.free_edges().len());
        println!("  platform vertices   {}", plat.iter().filter(|p| **p).count());
        println!("  size (mm)           {:.2} x {:.2} x {:.2}", hi.x - lo.x, hi.y - lo.y, hi.z - lo.z);
        for w in &l.warnings {
            println!("  warning: {}", w.message);
        }
    }
    Ok(())
}

/// `wireplan check`: read a schedule, re-simulate it, print every violation and a summary.
fn check_cmd(path: &Path, as_json: bool) -> Result<ExitCode> {
    let text = std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let schedule = wireplan::Schedule::from_json(&text).with_context(|| format!("{}: not a readable schedule", path.display()))?;
    let report = wireplan::check_schedule(&schedule);
    if as_json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        for v in &report.violations {
            println!("{} [{}]", v.message, v.kind);
        }
        let verdict = match (report.valid, report.complete) {
            (true, true) => "valid".to_string(),
            (true, false) => format!("valid but incomplete (status {})", report.status),
            (false, _) => format!("invalid, {} violation(s)", report.violations.len()),
        };
        println!(
            "{}: {verdict}: {} edges, {} steps, {} missing, {} colliding steps, {} unsupported, {} bad orientations, {} strips, total rotation {:.1}°",
            path.display(),
            report.edges,
            report.steps,
            report.missing,
            report.collisions,
            report.unsupported,
            report.bad_orientations,
            report.strips,
            report.total_rotation_deg
        );
    }
    Ok(ExitCode::from(if report.valid { 0 } else { 1 }))
}

fn run(cli: Cli) -> Result<ExitCode> {
    match cli.command {
        Command::Info { input, json } => info(&input, json).map(|_| ExitCode::SUCCESS),
        Command::Plan { input, output } => {
            let l = load(&input)?;
            let _ = output;
            anyhow::bail!("{}: read and placed ({} edges); the planner is not built yet", l.name, l.mesh.edges().len())
        }
        Command::Check { plan, json } => check_cmd(&plan, json),
        Command::Printer { default: _, check } => {
            let p = match check {
                Some(path) => {
                    let text = std::fs::read_to_string(&path).with_context(|| format!("cannot read {}", path.display()))?;
                    Printer::from_toml(&text).with_context(|| format!("printer profile {}", path.display()))?
                }
                None => Printer::default(),
            };
            print!("{}", p.to_toml());
            Ok(ExitCode::SUCCESS)
        }
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(code) => code,
        Err(err) => {
            if err.chain().any(|c| c.downcast_ref::<std::io::Error>().is_some_and(|e| e.kind() == std::io::ErrorKind::BrokenPipe)) {
                return ExitCode::SUCCESS;
            }
            eprintln!("wireplan: error: {err}");
            for cause in err.chain().skip(1) {
                eprintln!("  caused by: {cause}");
            }
            ExitCode::from(2)
        }
    }
}
