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
    /// Plan a print and write the schedule JSON. With no FILE, plans a bundled quad bunny
    /// at 80 mm and writes out/bunny_quad_im60.plan.json.
    ///
    /// Exit status: 0 when the plan is complete, 3 when it is infeasible or stuck (the
    /// partial plan is still written, with every unprinted edge and the reason), 2 on
    /// errors.
    Plan {
        #[command(flatten)]
        input: InputArgs,
        #[command(flatten)]
        method: MethodArgs,
        /// Where to write the schedule JSON (default: out/<name>.plan.json).
        #[arg(short, long, value_name = "FILE")]
        output: Option<PathBuf>,
        /// Order by Algorithm 2 alone, without the minimum-cut smooth contours of 5.2.
        #[arg(long)]
        no_min_cut: bool,
        /// The field that guides the contours: `height` (the paper's), `geodesic`
        /// (distance from the platform along the surface) or a direction `X,Y,Z`.
        #[arg(long, value_name = "FIELD", default_value = "height", value_parser = parse_field)]
        field: wireplan::plan::Field,
        /// Add per-stage timings to the schedule's stats (the JSON then differs run to run).
        #[arg(long)]
        timings: bool,
        #[command(flatten)]
        recovery: RecoveryArgs,
        #[command(flatten)]
        stiffness: StiffnessArgs,
        #[command(flatten)]
        outputs: OutputArgs,
    },
    /// Build the collision graph and print its statistics.
    Collide {
        #[command(flatten)]
        input: InputArgs,
        #[command(flatten)]
        method: MethodArgs,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Re-simulate a plan independently: every edge once, support, orientation and
    /// exact collisions. Exit 0 when valid, 1 with violations, 2 on unreadable input.
    Check {
        /// The schedule: JSON (wireplan-schedule version 1) or an annotated 3MF.
        plan: PathBuf,
        /// Print the report as JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Write the G-code of a plan (machine XYZ and B/C from the profile's kinematics).
    Gcode {
        /// The schedule: JSON or an annotated 3MF.
        plan: PathBuf,
        /// Where to write the G-code.
        #[arg(short, long, value_name = "FILE")]
        output: PathBuf,
        /// No warnings on stderr.
        #[arg(short, long)]
        quiet: bool,
    },
    /// Export a plan as an annotated 3MF (beam lattice in print order, schedule embedded)
    /// or as a plain core 3MF of its faces.
    Export {
        /// The schedule: JSON or an annotated 3MF.
        plan: PathBuf,
        #[command(flatten)]
        threemf: ThreeMfArgs,
    },
    /// Draw a plan: the print order (the paper's Figure 10) or the peeling levels
    /// (Figure 6) as SVG or PNG, and/or the HTML preview that plays the order.
    Render {
        /// The schedule: JSON or an annotated 3MF.
        plan: PathBuf,
        /// Picture to write: .svg or .png.
        #[arg(short, long, value_name = "FILE", required_unless_present = "html")]
        output: Option<PathBuf>,
        /// Colour by peeling level instead of print order.
        #[arg(long)]
        levels: bool,
        /// Camera azimuth about +z from +x, degrees.
        #[arg(long, value_name = "DEG", default_value_t = 30.0, allow_hyphen_values = true)]
        azimuth: f64,
        /// Camera elevation above the platform, degrees.
        #[arg(long, value_name = "DEG", default_value_t = 20.0, allow_hyphen_values = true)]
        elevation: f64,
        /// Picture size in pixels, WIDTHxHEIGHT.
        #[arg(long, value_name = "WxH", default_value = "800x600")]
        size: String,
        /// Also write the HTML preview here.
        #[arg(long, value_name = "FILE")]
        html: Option<PathBuf>,
    },
    /// Write a generated example mesh as OBJ (+z up, mm): the paper's figures and test shapes.
    Example {
        /// tetrahedron (Figure 5), cube-hole (Figure 11), woven-sticks (Figure 7),
        /// quad-sphere.
        #[arg(value_parser = ["tetrahedron", "cube-hole", "woven-sticks", "quad-sphere"])]
        name: String,
        /// Output OBJ file.
        #[arg(short, long, value_name = "FILE")]
        output: PathBuf,
    },
    /// Compare wireplan's plan with baselines (breadth-first, ascending height, a fixed
    /// On-the-Fly-Print-style order, WirePrint-style slicing for a vertical nozzle, and
    /// optionally CuraEngine WirePrint G-code): printed and unprintable edges, `check`'s
    /// verdict, strips, rotation, depiction errors, wire length and estimated time.
    Compare {
        #[command(flatten)]
        input: InputArgs,
        /// Print JSON instead of a table.
        #[arg(long, conflicts_with = "csv")]
        json: bool,
        /// Print CSV instead of a table.
        #[arg(long)]
        csv: bool,
        /// Add a row for this WirePrint G-code (CuraEngine with wireframe_enabled=true),
        /// sliced from the placed mesh that --write-stl writes.
        #[arg(long, value_name = "FILE")]
        wireprint_gcode: Option<PathBuf>,
        /// WirePrint-style layer height, mm. Default: the height whose wire length matches
        /// wireplan's plan.
        #[arg(long, value_name = "MM")]
        wireprint_layer: Option<f64>,
        /// Height band of the fixed-order baseline, mm. Default: the median edge length.
        #[arg(long, value_name = "MM")]
        band: Option<f64>,
        /// Samples on the surface and on the wires for the depiction measures.
        #[arg(long, value_name = "N", default_value_t = 6000)]
        samples: usize,
        /// Also write the placed mesh as binary STL (for CuraEngine), then compare.
        #[arg(long, value_name = "FILE")]
        write_stl: Option<PathBuf>,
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
    /// Refuse meshes with more edges than this (after welding).
    #[arg(long, value_name = "N", default_value_t = 15_000_000)]
    max_edges: usize,
    /// Refuse 3MF zip entries that decompress to more than this, MiB.
    #[arg(long, value_name = "MIB", default_value_t = 1024)]
    max_entry_mb: u64,
    /// Refuse XML nested deeper than this many elements (3MF).
    #[arg(long, value_name = "N", default_value_t = 64)]
    max_xml_depth: usize,
    /// Pair triangles back into quads where they form well-shaped quads (triangulated
    /// quad meshes from glTF, STL or 3MF); the shared diagonals are not printed.
    #[arg(long)]
    quads: bool,
    /// Turn short cycles of free edges (frame JSON, beam lattices, OBJ lines) into faces.
    #[arg(long)]
    faces_from_edges: bool,
    /// Move vertices within MM of the lowest point down onto the platform (after placement).
    #[arg(long, value_name = "MM")]
    flatten_base: Option<f64>,
    /// Cut the placed model MM above its lowest point, close the cut with platform edges,
    /// and rest it on the cut (before --flatten-base, when both are given).
    #[arg(long, value_name = "MM")]
    cut_base: Option<f64>,
}

impl InputArgs {
    fn prep_options(&self) -> wireplan::prep::PrepOptions {
        wireplan::prep::PrepOptions {
            quads: self.quads.then(Default::default),
            faces: self.faces_from_edges.then(Default::default),
            cut_base_mm: self.cut_base,
            flatten_base_mm: self.flatten_base,
        }
    }

    fn limits(&self) -> ReadLimits {
        ReadLimits {
            max_file_bytes: self.max_file_mb.saturating_mul(1 << 20),
            max_entry_bytes: self.max_entry_mb.saturating_mul(1 << 20),
            max_vertices: self.max_vertices,
            max_edges: self.max_edges,
            max_xml_depth: self.max_xml_depth,
        }
    }
}

/// The 3MF outputs, shared by `plan` and `export`.
#[derive(Args, Clone, Default)]
struct ThreeMfArgs {
    /// Write the annotated 3MF (beam lattice in print order, schedule embedded) here.
    #[arg(long = "3mf", value_name = "FILE")]
    three_mf: Option<PathBuf>,
    /// Write a plain core 3MF of the faces (triangles only, for slicers) here.
    #[arg(long = "3mf-core", value_name = "FILE")]
    three_mf_core: Option<PathBuf>,
}

/// Outputs `plan` writes besides the schedule JSON.
#[derive(Args, Clone, Default)]
struct OutputArgs {
    /// Also write the G-code here.
    #[arg(long, value_name = "FILE")]
    gcode: Option<PathBuf>,
    #[command(flatten)]
    threemf: ThreeMfArgs,
    /// Also write the HTML preview here.
    #[arg(long, value_name = "FILE")]
    html: Option<PathBuf>,
}

#[derive(Args, Clone)]
struct MethodArgs {
    /// Collision detection: `exact` (default) or `sampled` (the paper's method, tip
    /// sampled along each edge; for comparison).
    #[arg(long, value_name = "METHOD", default_value = "exact", value_parser = ["exact", "sampled"])]
    method: String,
    /// Tip samples per edge for `--method sampled`.
    #[arg(long, value_name = "N", default_value_t = 3)]
    samples: usize,
}

impl MethodArgs {
    fn method(&self) -> wireplan::collide::Method {
        match self.method.as_str() {
            "sampled" => wireplan::collide::Method::Sampled { samples: self.samples.max(2) },
            _ => wireplan::collide::Method::Exact,
        }
    }
}

/// A progress bar on stderr that shows itself only on a terminal, without `--quiet`,
/// and only once the work has taken more than a second.
struct Progress {
    bar: indicatif::ProgressBar,
    start: std::time::Instant,
    enabled: bool,
    shown: std::sync::atomic::AtomicBool,
}

impl Progress {
    fn new(label: &'static str, quiet: bool) -> Progress {
        use std::io::IsTerminal;
        let bar = indicatif::ProgressBar::hidden();
        bar.set_style(
            indicatif::ProgressStyle::with_template("{prefix} [{bar:40}] {pos}/{len} ({eta} left)")
                .expect("static template")
                .progress_chars("=> "),
        );
        bar.set_prefix(label);
        Progress { bar, start: std::time::Instant::now(), enabled: !quiet && std::io::stderr().is_terminal(), shown: false.into() }
    }
    fn update(&self, done: usize, total: usize) {
        if !self.enabled {
            return;
        }
        if !self.shown.load(std::sync::atomic::Ordering::Relaxed) && self.start.elapsed().as_secs_f64() > 1.0 {
            self.shown.store(true, std::sync::atomic::Ordering::Relaxed);
            self.bar.set_draw_target(indicatif::ProgressDrawTarget::stderr());
        }
        self.bar.set_length(total as u64);
        self.bar.set_position(done as u64);
    }
    fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

/// A mesh read, validated and placed, with where it came from.
struct Loaded {
    name: String,
    format: Format,
    /// The mesh as read (validated, not placed), for re-placing (`--orient auto`).
    unplaced: WireMesh,
    /// How it was placed.
    place_opts: PlaceOptions,
    mesh: WireMesh,
    placement: wireplan::Placement,
    printer: Printer,
    warnings: Vec<wireplan::Warning>,
    prep: wireplan::prep::PrepReport,
}

fn load(input: &InputArgs) -> Result<Loaded> {
    let printer = match &input.printer {
        Some(p) => {
            let text = std::fs::read_to_string(p).with_context(|| format!("cannot read printer profile {}", p.display()))?;
            Printer::from_toml(&text).with_context(|| format!("printer profile {}", p.display()))?
        }
        None => Printer::default(),
    };
    let limits = input.limits();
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
    let (mesh, mut warnings) = WireMesh::try_new(raw).with_context(|| format!("{name}: invalid mesh"))?;
    limits.check_edges(mesh.edges().len(), Path::new(&name))?;
    let prep_opts = input.prep_options();
    let (mesh, prep) = wireplan::prep::prepare_connectivity(&mesh, &prep_opts).with_context(|| format!("{name}: cannot prepare the mesh"))?;
    let opts = PlaceOptions {
        up: input.up.unwrap_or(format.default_up()),
        extra_rotation: DMat3::IDENTITY,
        unit_mm,
        height_mm: input.height.or(default_height),
    };
    let (placed, placement) = place(&mesh, &opts).with_context(|| format!("{name}: cannot place the model"))?;
    if placement.grounded_snapped.0 > 0 {
        warnings.push(wireplan::Warning {
            kind: "grounded-snapped",
            message: format!("{} grounded vertices put onto the platform (lifted by up to {:.3} mm)", placement.grounded_snapped.0, placement.grounded_snapped.1),
        });
    }
    let above = wireplan::place::grounded_above_platform(&placed, printer.platform_tolerance_mm);
    if let Some(&v) = above.first() {
        let which = if above.len() == 1 { "1 vertex marked grounded lies".to_string() } else { format!("{} vertices marked grounded lie", above.len()) };
        let message = format!(
            "{which} more than {} mm above the platform once placed, too far to be put onto it (vertex {v} at z = {:.3} mm): not treated as resting on it",
            wireplan::tolerance::GROUNDED_SNAP_MM,
            placed.vertices()[v].z
        );
        warnings.push(wireplan::Warning { kind: "grounded-above-platform", message });
    }
    let base_prep = prep_opts.cut_base_mm.is_some() || prep_opts.flatten_base_mm.is_some();
    let (placed, placement, prep) = wireplan::prep::prepare_base(&placed, &placement, &prep_opts, prep).with_context(|| format!("{name}: cannot prepare the base"))?;
    warnings.extend(prep.summary());
    // Recovery may place the model again (`--orient auto`). After base preparation the
    // prepared, placed mesh is what it starts from (placing it again is the identity).
    let (unplaced, place_opts) = if base_prep {
        (placed.clone(), PlaceOptions { up: wireplan::UpAxis::PosZ, extra_rotation: DMat3::IDENTITY, unit_mm: 1.0, height_mm: None })
    } else {
        (mesh, opts)
    };
    Ok(Loaded { name, format, unplaced, place_opts, mesh: placed, placement, printer, warnings, prep })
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
        "prep": l.prep,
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
    let schedule = io::read_schedule(path).context("not a readable schedule")?;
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
        Command::Plan { input, method, output, no_min_cut, field, timings, recovery, stiffness, outputs } => {
            plan_cmd(&input, &method, output, (no_min_cut, field), timings, &recovery, &stiffness, &outputs)
        }
        Command::Collide { input, method, json } => {
            let l = load(&input)?;
            let dirs = l.printer.orientations();
            let progress = Progress::new("collision graph", input.quiet);
            let update = |d: usize, t: usize| progress.update(d, t);
            let opts = wireplan::collide::CollideOptions { method: Some(method.method()), progress: Some(&update), cancel: Some(&INTERRUPTED) };
            let g = wireplan::collide::collide(&l.mesh, &l.printer, &dirs, &opts);
            progress.finish();
            let g = g?;
            let st = g.stats();
            if json {
                let mut v = serde_json::to_value(st)?;
                v["file"] = json!(l.name);
                v["peak_memory_bytes"] = json!(peak_memory_bytes());
                println!("{}", serde_json::to_string_pretty(&v)?);
            } else {
                println!("{}: collision graph ({})", l.name, st.method);
                println!("  nodes                     {}", st.nodes);
                println!("  orientations              {}", st.orientations);
                println!("  pairs considered          {}", st.pairs_considered);
                println!("  orientation tests         {}", st.orientation_tests);
                println!("  arcs                      {}", st.arcs);
                println!("  mean orientations / arc   {:.1}", st.mean_orientations_per_arc);
                println!("  closed in empty graph     {}", st.closed_in_empty_graph);
                println!("  time                      {:.1} ms", st.millis);
                if let Some(p) = peak_memory_bytes() {
                    println!("  peak memory               {:.1} MiB", p as f64 / (1 << 20) as f64);
                }
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Check { plan, json } => check_cmd(&plan, json),
        Command::Gcode { plan, output, quiet } => {
            let s = io::read_schedule(&plan).context("not a readable schedule")?;
            write_gcode_file(&s, &output, quiet)?;
            Ok(ExitCode::SUCCESS)
        }
        Command::Export { plan, threemf } => {
            if threemf.three_mf.is_none() && threemf.three_mf_core.is_none() {
                anyhow::bail!("nothing to export: give --3mf FILE and/or --3mf-core FILE");
            }
            let s = io::read_schedule(&plan).context("not a readable schedule")?;
            write_3mf_files(&s, &threemf)?;
            Ok(ExitCode::SUCCESS)
        }
        Command::Render { plan, output, levels, azimuth, elevation, size, html } => {
            let s = io::read_schedule(&plan).context("not a readable schedule")?;
            render_cmd(&s, output.as_deref(), levels, azimuth, elevation, &size, html.as_deref())?;
            Ok(ExitCode::SUCCESS)
        }
        Command::Example { name, output } => {
            let raw = match name.as_str() {
                "tetrahedron" => wireplan::generate::tetrahedron(30.0),
                "cube-hole" => wireplan::generate::cube_with_blind_hole(4, 1, 2, 10.0),
                "woven-sticks" => wireplan::generate::woven_sticks(2.0),
                _ => wireplan::generate::quad_sphere(8, 40.0),
            };
            let (mesh, _) = WireMesh::try_new(raw)?;
            let text = io::obj_text(&mesh, &format!("wireplan example {name} (generated; +z up, mm)"));
            io::write_atomic(&output, text.as_bytes())?;
            Ok(ExitCode::SUCCESS)
        }
        Command::Compare { input, json, csv, wireprint_gcode, wireprint_layer, band, samples, write_stl } => {
            compare_cmd(&input, json, csv, wireprint_gcode.as_deref(), wireprint_layer, band, samples, write_stl.as_deref())
        }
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

#[derive(Args, Clone)]
struct RecoveryArgs {
    /// Plan exactly as the paper does: no alternative constraint choices and no edge
    /// splitting when the plan is stuck or infeasible.
    #[arg(long)]
    no_recovery: bool,
    /// `auto`: when the model as placed does not plan complete, try its stable resting
    /// orientations (largest contact first) until one does; the rotation is written into
    /// every output. `keep` (default): plan the model as placed.
    #[arg(long, value_name = "MODE", default_value = "keep", value_parser = ["keep", "auto"])]
    orient: String,
}

/// The stiffness analysis of `plan` (issue 16).
#[derive(Args, Clone)]
struct StiffnessArgs {
    /// `off`: no analysis (the plan as before); `report`: every step's self-weight
    /// deflection and touch compliance in the schedule's `stiffness`; `order` (ordering by
    /// touch compliance) is not implemented yet and is refused.
    #[arg(long, value_name = "MODE", default_value = "report", value_parser = ["off", "report", "order"])]
    stiffness: String,
    /// Warn about steps whose touch compliance exceeds X mm/N.
    #[arg(long, value_name = "X")]
    max_touch_compliance: Option<f64>,
}

/// The material of the analysis: the frame JSON's `material_properties`, else the profile's.
fn stiffness_material(l: &Loaded, input: &InputArgs) -> Result<wireplan::schedule::StiffnessMaterial> {
    if let (Format::Frame, Some(path)) = (l.format, &input.file) {
        let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
        if let Some(m) = io::read_frame_material(&bytes, path)? {
            wireplan::stiffness::validate_material(&m, &format!("{}: material_properties.", path.display()))?;
            return Ok(m);
        }
    }
    let m = wireplan::stiffness::material_from_profile(&l.printer);
    wireplan::stiffness::validate_material(&m, "material.")?;
    Ok(m)
}

#[allow(clippy::too_many_arguments)]
fn plan_cmd(
    input: &InputArgs,
    method: &MethodArgs,
    output: Option<PathBuf>,
    (no_min_cut, field): (bool, wireplan::plan::Field),
    timings: bool,
    recovery: &RecoveryArgs,
    stiffness: &StiffnessArgs,
    outputs: &OutputArgs,
) -> Result<ExitCode> {
    if stiffness.stiffness == "order" {
        // Issue 16's ordering by touch compliance is not built yet: refused rather than
        // silently planned as `report`.
        anyhow::bail!("--stiffness order is not implemented yet (issue 16); use --stiffness report for the figures or off");
    }
    let l = load(input)?;
    if let Some(x) = stiffness.max_touch_compliance {
        if !(x.is_finite() && x > 0.0) {
            anyhow::bail!("--max-touch-compliance {x}: must be a positive number of mm/N");
        }
    }
    let material = if stiffness.stiffness == "off" { None } else { Some(stiffness_material(&l, input)?) };
    let out = match output {
        Some(p) => p,
        None => {
            let stem = Path::new(l.name.trim_start_matches("bundled:")).file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "model".into());
            PathBuf::from("out").join(format!("{stem}.plan.json"))
        }
    };
    if !input.quiet {
        for w in &l.warnings {
            eprintln!("wireplan: warning: {}: {}", l.name, w.message);
        }
    }
    let progress = Progress::new("collision graph", input.quiet);
    let update = |d: usize, t: usize| progress.update(d, t);
    let opts = wireplan::collide::CollideOptions { method: Some(method.method()), progress: Some(&update), cancel: Some(&INTERRUPTED) };
    let popts = wireplan::plan::PlanOptions { min_cut: !no_min_cut, field, timings, ..Default::default() };
    let ropts = wireplan::recover::RecoverOptions { enabled: !recovery.no_recovery, orient_auto: recovery.orient == "auto", ..Default::default() };
    let rec = wireplan::recover::plan_recovering(&l.unplaced, &l.place_opts, &l.printer, &popts, &ropts, &opts);
    progress.finish();
    let rec = rec?;
    // Interrupted after the last check inside planning: write nothing.
    if INTERRUPTED.load(std::sync::atomic::Ordering::SeqCst) {
        return Err(wireplan::collide::CollideError::Interrupted.into());
    }
    let mut sched = rec.schedule;
    sched.extra.insert("source".into(), json!(l.name));
    sched.extra.insert("placement".into(), serde_json::to_value(&rec.placement)?);
    sched.extra.insert("warnings".into(), serde_json::to_value(&l.warnings)?);
    if !l.prep.is_empty() {
        sched.extra.insert("prep".into(), serde_json::to_value(&l.prep)?);
    }
    if let Some(m) = &material {
        let rep = wireplan::stiffness::analyse(&sched, m).context("stiffness analysis")?;
        if let Some(x) = stiffness.max_touch_compliance {
            let over: Vec<usize> = rep
                .per_step
                .iter()
                .enumerate()
                .filter(|(_, p)| [p.start_compliance_mm_per_n, p.end_compliance_mm_per_n].into_iter().flatten().any(|c| c > x))
                .map(|(k, _)| k)
                .collect();
            if !over.is_empty() && !input.quiet {
                eprintln!("wireplan: warning: {} step(s) touch wire more compliant than {x} mm/N (first: step {})", over.len(), over[0]);
            }
        }
        sched.stiffness = Some(rep);
    }
    if out.starts_with("out") {
        // The default folder, made only now that there is something to write.
        std::fs::create_dir_all("out").context("cannot create the output folder out/")?;
    }
    io::write_atomic(&out, sched.to_json().as_bytes())?;
    // With no input (the bundled example) every output is written beside the JSON, to show
    // what wireplan makes: G-code, the annotated 3MF, the HTML preview and the picture.
    let mut outputs = outputs.clone();
    if input.file.is_none() {
        let name = out.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "plan".into());
        let stem = name.strip_suffix(".plan.json").or_else(|| name.strip_suffix(".json")).unwrap_or(&name).to_string();
        let with = |ext: &str| out.with_file_name(format!("{stem}{ext}"));
        outputs.gcode.get_or_insert_with(|| with(".gcode"));
        outputs.threemf.three_mf.get_or_insert_with(|| with(".3mf"));
        outputs.html.get_or_insert_with(|| with(".html"));
        render_cmd(&sched, Some(&with(".order.svg")), false, 30.0, 20.0, "800x600", None)?;
    }
    write_outputs(&sched, &outputs, input.quiet)?;
    if !input.quiet {
        let st = &sched.stats;
        eprintln!(
            "wireplan: {}: {} — {} of {} edges in {} strips, {} peeling levels, arcs {} → {} after pruning; wrote {}",
            l.name,
            sched.status,
            sched.steps.len(),
            sched.edges.len(),
            st.get("strips").unwrap_or(&json!(0)),
            st.get("levels").unwrap_or(&json!(0)),
            st.get("arcs").unwrap_or(&json!(0)),
            st.get("arcs_after_pruning").unwrap_or(&json!(0)),
            out.display()
        );
        if let Some(long) = st.get("strands_over_max_strand").and_then(|v| v.as_array()).filter(|a| !a.is_empty()) {
            eprintln!(
                "wireplan: warning: {} strands are longer than the profile's max_strand_mm ({} mm), e.g. step {}",
                long.len(),
                sched.printer.gcode.max_strand_mm,
                long[0]
            );
        }
        for u in sched.unprinted.iter().take(10) {
            eprintln!("  unprinted edge {}: {}", u.edge, u.reason);
        }
        if sched.unprinted.len() > 10 {
            eprintln!("  ... and {} more unprinted edges (see the JSON)", sched.unprinted.len() - 10);
        }
    }
    Ok(if sched.status == wireplan::Status::Complete { ExitCode::SUCCESS } else { ExitCode::from(3) })
}

/// The outputs `plan` writes besides the schedule JSON.
fn write_outputs(s: &wireplan::Schedule, outputs: &OutputArgs, quiet: bool) -> Result<()> {
    if let Some(path) = &outputs.gcode {
        write_gcode_file(s, path, quiet)?;
    }
    write_3mf_files(s, &outputs.threemf)?;
    if let Some(path) = &outputs.html {
        let page = wireplan::render::render_html(s).context("cannot build the HTML preview")?;
        io::write_atomic(path, page.as_bytes())?;
    }
    Ok(())
}

fn write_gcode_file(s: &wireplan::Schedule, path: &Path, quiet: bool) -> Result<()> {
    let text = io::write_gcode(s).context("cannot write G-code")?;
    io::write_atomic(path, text.as_bytes())?;
    if !quiet {
        let long = io::gcode::long_strands(s);
        if let Some((i, len)) = long.first() {
            eprintln!(
                "wireplan: warning: {} strand(s) longer than max_strand_mm = {} mm, the first at step {i} ({len:.1} mm)",
                long.len(),
                s.printer.gcode.max_strand_mm
            );
        }
        if s.status != wireplan::Status::Complete {
            eprintln!("wireplan: warning: the plan is {}: the G-code prints only its {} scheduled steps", s.status, s.steps.len());
        }
    }
    Ok(())
}

fn write_3mf_files(s: &wireplan::Schedule, args: &ThreeMfArgs) -> Result<()> {
    if let Some(path) = &args.three_mf {
        let bytes = io::write_annotated_3mf(s).context("cannot write the annotated 3MF")?;
        io::write_atomic(path, &bytes)?;
    }
    if let Some(path) = &args.three_mf_core {
        let bytes = io::write_core_3mf(s).context("cannot write the core 3MF")?;
        io::write_atomic(path, &bytes)?;
    }
    Ok(())
}

fn render_cmd(s: &wireplan::Schedule, output: Option<&Path>, levels: bool, azimuth: f64, elevation: f64, size: &str, html: Option<&Path>) -> Result<()> {
    use wireplan::render::{Colouring, View};
    let (w, h) = size
        .split_once(['x', 'X'])
        .and_then(|(w, h)| Some((w.trim().parse::<u32>().ok()?, h.trim().parse::<u32>().ok()?)))
        .with_context(|| format!("--size {size}: expected WIDTHxHEIGHT, for example 800x600"))?;
    let view = View { azimuth_deg: azimuth, elevation_deg: elevation, width: w, height: h, colouring: if levels { Colouring::Levels } else { Colouring::Order } };
    if let Some(path) = output {
        let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
        let bytes = match ext.as_deref() {
            Some("svg") => wireplan::render::render_svg(s, &view)?.into_bytes(),
            Some("png") => wireplan::render::render_png(s, &view)?,
            _ => anyhow::bail!("{}: unknown picture type (use .svg or .png)", path.display()),
        };
        io::write_atomic(path, &bytes)?;
    }
    if let Some(path) = html {
        let page = wireplan::render::render_html(s).context("cannot build the HTML preview")?;
        io::write_atomic(path, page.as_bytes())?;
    }
    Ok(())
}

fn parse_field(s: &str) -> Result<wireplan::plan::Field, String> {
    match s {
        "height" => Ok(wireplan::plan::Field::Height),
        "geodesic" => Ok(wireplan::plan::Field::Geodesic),
        _ => {
            let parts: Vec<f64> = s.split(',').map(|p| p.trim().parse::<f64>()).collect::<Result<_, _>>().map_err(|_| format!("`{s}` is not height, geodesic or a direction X,Y,Z"))?;
            match parts[..] {
                [x, y, z] if (x * x + y * y + z * z) > 1e-12 && [x, y, z].iter().all(|c| c.is_finite()) => Ok(wireplan::plan::Field::Direction([x, y, z])),
                _ => Err(format!("`{s}` is not height, geodesic or a non-zero direction X,Y,Z")),
            }
        }
    }
}

/// `wireplan compare`: the comparison table (or JSON/CSV) on stdout.
#[allow(clippy::too_many_arguments)]
fn compare_cmd(input: &InputArgs, as_json: bool, as_csv: bool, gcode: Option<&Path>, layer: Option<f64>, band: Option<f64>, samples: usize, write_stl: Option<&Path>) -> Result<ExitCode> {
    use wireplan::compare::{self, CompareOptions, WireprintLayer};
    let l = load(input)?;
    if let Some(path) = write_stl {
        io::write_atomic(path, &io::stl_write::stl_bytes(&l.mesh))?;
    }
    let cura = match gcode {
        Some(path) => {
            let limits = input.limits();
            let bytes = io::read_bytes(path, &limits)?;
            let text = String::from_utf8_lossy(&bytes);
            Some(io::gcode_read::read_gcode(&text, 50_000_000).with_context(|| format!("{}: not readable G-code", path.display()))?)
        }
        None => None,
    };
    let opts = CompareOptions {
        wireprint_layer: layer.map_or(WireprintLayer::MatchWireplan, WireprintLayer::Fixed),
        fixed_band_mm: band,
        depict: wireplan::depict::DepictOptions { surface_samples: samples.max(1), wire_samples: samples.max(1) },
        ..CompareOptions::default()
    };
    let c = compare::compare(&l.mesh, &l.printer, cura.as_ref(), &opts).with_context(|| format!("{}: cannot compare", l.name))?;
    if as_json {
        let mut v = serde_json::to_value(&c)?;
        v["file"] = json!(l.name);
        // The WirePrint-style wireframe itself, in the printing frame, for tools that show
        // it beside the plan (the Blender add-on).
        if let Some(s) = c.row("wireprint-style").and_then(|r| r.schedule.as_ref()) {
            v["wireprint_wireframe"] = json!({ "vertices": s.vertices, "edges": s.edges, "steps": s.steps });
        }
        if let Some(g) = &cura {
            v["wireprint_gcode"] = serde_json::to_value(g)?;
        }
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else if as_csv {
        print!("{}", compare::csv(&c));
    } else {
        println!("{}: {} edges, {} faces, {} orientations", l.name, c.edges, c.faces, c.orientations);
        print!("{}", compare::table(&c));
    }
    Ok(ExitCode::SUCCESS)
}

/// Peak resident memory of this process (Linux `VmHWM`), bytes.
fn peak_memory_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Raised by the first Ctrl-C (SIGINT): the collision graph and the planner stop at their
/// next check, nothing is written, and the exit code is 130. A second Ctrl-C exits at once.
static INTERRUPTED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

fn main() -> ExitCode {
    let cli = Cli::parse();
    // Only the commands that check the flag catch Ctrl-C; the others keep the default
    // (their outputs are written atomically). The shutdown goes first: it is armed once
    // the first signal has set the flag.
    if matches!(cli.command, Command::Plan { .. } | Command::Collide { .. }) {
        let _ = signal_hook::flag::register_conditional_shutdown(signal_hook::consts::SIGINT, 130, &INTERRUPTED);
        let _ = signal_hook::flag::register(signal_hook::consts::SIGINT, &INTERRUPTED);
    }
    let result = run(cli);
    if INTERRUPTED.load(std::sync::atomic::Ordering::SeqCst) {
        eprintln!("wireplan: interrupted");
        return ExitCode::from(130);
    }
    match result {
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
