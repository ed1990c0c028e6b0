//! The `wireplan` command line: flags (`cli::args`) to library options, one library call
//! per command, the output files and the exit code. Holds no planning logic: loading is
//! `wireplan::pipeline`, the reports are `wireplan::report`.

mod cli;

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::{Context, Result};
use clap::Parser;

use cli::args::{Cli, Command, InputArgs, MethodArgs, OutputArgs, RecoveryArgs, StiffnessArgs, ThreeMfArgs};
use cli::progress::Progress;
use wireplan::io;
use wireplan::report::{self, CheckText, CollideReport, InfoReport, PlanSummary};
use wireplan::{pipeline, Printer, Schedule, Status, WireMesh};

/// Raised by the first Ctrl-C (SIGINT): the collision graph and the planner stop at their
/// next check, nothing is written, and the exit code is 130. A second Ctrl-C exits at once.
static INTERRUPTED: AtomicBool = AtomicBool::new(false);

fn run(cli: Cli) -> Result<ExitCode> {
    match cli.command {
        Command::Info { input, json } => {
            let r = InfoReport::new(&input.load()?);
            if json {
                println!("{}", serde_json::to_string_pretty(&r)?);
            } else {
                print!("{r}");
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Plan { input, method, output, no_min_cut, field, timings, strips, recovery, stiffness, outputs } => {
            let strips = strips.parse::<wireplan::plan::StripRule>().map_err(anyhow::Error::msg)?;
            let popts = wireplan::plan::PlanOptions { min_cut: !no_min_cut, field, timings, strips, ..Default::default() };
            plan_cmd(&input, &method, output, popts, &recovery, &stiffness, &outputs)
        }
        Command::Collide { input, method, json } => collide_cmd(&input, &method, json),
        Command::Check { plan, json } => {
            let schedule = io::read_schedule(&plan).context("not a readable schedule")?;
            let report = wireplan::check_schedule(&schedule);
            if json {
                println!("{}", serde_json::to_string_pretty(&report)?);
            } else {
                print!("{}", CheckText { file: &plan, report: &report });
            }
            Ok(ExitCode::from(if report.valid { 0 } else { 1 }))
        }
        Command::Simulate(a) => {
            let r = wireplan::simulate::simulate_files(&a.gcode, &a.plan)?;
            let text = if a.json { serde_json::to_string_pretty(&r)? + "\n" } else { r.text(&a.gcode.display().to_string(), 20) };
            std::io::Write::write_all(&mut std::io::stdout(), text.as_bytes())?;
            Ok(ExitCode::from(u8::from(r.colliding_moves > 0)))
        }
        Command::Gcode { plan, output, quiet } => {
            let s = io::read_schedule(&plan).context("not a readable schedule")?;
            write_gcode_file(&s, &output)?;
            if !quiet {
                for w in [report::long_strand_warning(&s), report::incomplete_gcode_warning(&s)].into_iter().flatten() {
                    eprintln!("{w}");
                }
            }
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
        Command::Render { plan, output, levels, compliance, azimuth, elevation, size, html } => {
            use wireplan::output::render::Colouring;
            let s = io::read_schedule(&plan).context("not a readable schedule")?;
            let colouring = match (levels, compliance) {
                (true, _) => Colouring::Levels,
                (_, true) => Colouring::Compliance,
                _ => Colouring::Order,
            };
            render_cmd(&s, &plan, output.as_deref(), colouring, azimuth, elevation, &size, html.as_deref())?;
            Ok(ExitCode::SUCCESS)
        }
        Command::Example { name, output } => {
            let (mesh, _) = WireMesh::try_new(name.mesh())?;
            let text = io::obj_text(&mesh, &format!("wireplan example {} (generated; +z up, mm)", name.name()));
            io::write_atomic(&output, text.as_bytes())?;
            Ok(ExitCode::SUCCESS)
        }
        Command::Compare { input, json, csv, wireprint_gcode, wireprint_layer, band, samples, write_stl, cache } => {
            let layer = wireprint_layer.map_or(wireplan::compare::WireprintLayer::MatchWireplan, wireplan::compare::WireprintLayer::Fixed);
            let graphs = cache.graph_cache();
            let opts = wireplan::compare::CompareOptions {
                wireprint_layer: layer,
                fixed_band_mm: band,
                depict: wireplan::depict::DepictOptions { surface_samples: samples.max(1), wire_samples: samples.max(1) },
                graph_cache: graphs.as_ref(),
                ..Default::default()
            };
            let done = compare_cmd(&input, json, csv, wireprint_gcode.as_deref(), &opts, write_stl.as_deref());
            cache_notes(graphs.as_ref(), input.quiet);
            done
        }
        Command::Printer { default: _, check, list, show } => {
            // `--default`, `--check`, `--list` and `--show` are one required choice: with
            // none of the others it is `--default`.
            if list {
                for (name, what) in wireplan::printer::PRESETS {
                    println!("{name:<14} {what}");
                }
                return Ok(ExitCode::SUCCESS);
            }
            let p = match (check, show) {
                (Some(path), _) => io::read_printer(&path)?,
                (_, Some(name)) => Printer::preset(&name).with_context(|| {
                    let names: Vec<&str> = wireplan::printer::PRESETS.iter().map(|(n, _)| *n).collect();
                    format!("no preset named {name:?}; the presets are {}", names.join(", "))
                })?,
                _ => Printer::default(),
            };
            print!("{}", p.to_toml());
            Ok(ExitCode::SUCCESS)
        }
    }
}

/// The material of the stiffness analysis: the frame JSON's `material_properties`, else
/// the profile's.
fn stiffness_material(l: &pipeline::Loaded, input: &InputArgs) -> Result<wireplan::schedule::StiffnessMaterial> {
    if let (io::Format::Frame, Some(path)) = (l.format, &input.file) {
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
fn plan_cmd(input: &InputArgs, method: &MethodArgs, output: Option<PathBuf>, popts: wireplan::plan::PlanOptions, recovery: &RecoveryArgs, stiffness: &StiffnessArgs, outputs: &OutputArgs) -> Result<ExitCode> {
    if let Some(x) = stiffness.max_touch_compliance {
        if !(x.is_finite() && x > 0.0) {
            anyhow::bail!("--max-touch-compliance {x}: must be a positive number of mm/N");
        }
    }
    let l = input.load()?;
    let material = if stiffness.stiffness == "off" { None } else { Some(stiffness_material(&l, input)?) };
    let mut popts = popts;
    if stiffness.stiffness == "order" {
        popts.touch = material.map(|material| wireplan::plan::TouchOptions { material, max_compliance: stiffness.max_touch_compliance });
    }
    let out = output.unwrap_or_else(|| pipeline::default_plan_path(&l.name));
    if !input.quiet {
        eprint!("{}", report::load_messages(&l));
    }
    let progress = Progress::new("collision graph", input.quiet, input.progress);
    let update = |d: usize, t: usize| progress.update(d, t);
    let cache = method.cache.graph_cache();
    let copts = wireplan::collide::CollideOptions { method: Some(method.method()), progress: Some(&update), cancel: Some(&INTERRUPTED), cache: cache.as_ref() };
    let ropts = wireplan::recover::RecoverOptions { enabled: !recovery.no_recovery, orient_auto: recovery.orient == "auto", ..Default::default() };
    let rec = pipeline::plan(&l, &popts, &ropts, &copts);
    progress.finish();
    cache_notes(cache.as_ref(), input.quiet);
    let mut sched = rec?.schedule;
    // Interrupted after the last check inside planning: write nothing.
    if INTERRUPTED.load(Ordering::SeqCst) {
        return Err(wireplan::collide::CollideError::Interrupted.into());
    }
    if let Some(m) = &material {
        let rep = wireplan::stiffness::analyse(&sched, m).context("stiffness analysis")?;
        if let Some(x) = stiffness.max_touch_compliance {
            let over: Vec<usize> = rep.per_step.iter().enumerate().filter(|(_, p)| [p.start_compliance_mm_per_n, p.end_compliance_mm_per_n].into_iter().flatten().any(|c| c > x)).map(|(k, _)| k).collect();
            if !over.is_empty() {
                let w = wireplan::mesh::Warning {
                    kind: wireplan::mesh::WarningKind::TouchCompliance,
                    message: format!("{} step(s) touch wire more compliant than {x} mm/N (first: step {})", over.len(), over[0]),
                };
                if !input.quiet {
                    eprintln!("wireplan: warning: {}", w.message);
                }
                sched.warnings.get_or_insert_with(Vec::new).push(w);
            }
        }
        sched.stiffness = Some(rep);
    }
    if out.starts_with("out") {
        // The default folder, made only now that there is something to write.
        std::fs::create_dir_all("out").context("cannot create the output folder out/")?;
    }
    // With no input (the bundled example) every output is written beside the JSON, to show
    // what wireplan makes: G-code, the annotated 3MF, the HTML preview and the picture.
    let mut outputs = outputs.clone();
    let mut order_svg = None;
    if input.file.is_none() {
        let c = pipeline::companion_paths(&out);
        outputs.gcode.get_or_insert(c.gcode);
        outputs.threemf.three_mf.get_or_insert(c.three_mf);
        outputs.html.get_or_insert(c.html);
        order_svg = Some(c.order_svg);
    }
    // The outputs are independent: two at a time, the JSON and the 3MF (which holds it) on
    // one core, the pictures and the G-code on the other.
    let (packages, pictures) = rayon::join(
        || -> Result<()> {
            io::write_atomic(&out, sched.to_json().as_bytes())?;
            write_3mf_files(&sched, &outputs.threemf)
        },
        || -> Result<()> {
            if let Some(svg) = &order_svg {
                render_cmd(&sched, &out, Some(svg), wireplan::output::render::Colouring::Order, 30.0, 20.0, "800x600", None)?;
            }
            if let Some(path) = &outputs.gcode {
                write_gcode_file(&sched, path)?;
                // The long strands are in the summary below, said once.
                if let Some(w) = report::incomplete_gcode_warning(&sched).filter(|_| !input.quiet) {
                    eprintln!("{w}");
                }
            }
            if let Some(path) = &outputs.html {
                let page = wireplan::output::render::render_html(&sched).context("cannot build the HTML preview")?;
                io::write_atomic(path, page.as_bytes())?;
            }
            Ok(())
        },
    );
    packages?;
    pictures?;
    if !input.quiet {
        eprint!("{}", PlanSummary { name: &l.name, schedule: &sched, written: &out });
    }
    Ok(if sched.status == Status::Complete { ExitCode::SUCCESS } else { ExitCode::from(3) })
}

fn collide_cmd(input: &InputArgs, method: &MethodArgs, json: bool) -> Result<ExitCode> {
    let l = input.load()?;
    let dirs = l.printer.orientations();
    let progress = Progress::new("collision graph", input.quiet, input.progress);
    let update = |d: usize, t: usize| progress.update(d, t);
    let cache = method.cache.graph_cache();
    let opts = wireplan::collide::CollideOptions { method: Some(method.method()), progress: Some(&update), cancel: Some(&INTERRUPTED), cache: cache.as_ref() };
    let g = wireplan::collide::collide(&l.mesh, &l.printer, &dirs, &opts);
    progress.finish();
    cache_notes(cache.as_ref(), input.quiet);
    let g = g?;
    let r = CollideReport { file: &l.name, stats: g.stats(), peak_memory_bytes: peak_memory_bytes() };
    if json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        print!("{r}");
    }
    Ok(ExitCode::SUCCESS)
}

/// What the graph cache did, on stderr unless quiet.
fn cache_notes(cache: Option<&wireplan::collide::GraphCache>, quiet: bool) {
    if let (Some(c), false) = (cache, quiet) {
        c.notes().iter().for_each(|n| eprintln!("wireplan: {n}"));
    }
}

fn write_gcode_file(s: &Schedule, path: &Path) -> Result<()> {
    let text = wireplan::output::gcode_text(s).context("cannot write G-code")?;
    io::write_atomic(path, text.as_bytes())?;
    Ok(())
}

fn write_3mf_files(s: &Schedule, args: &ThreeMfArgs) -> Result<()> {
    if let Some(path) = &args.three_mf {
        let bytes = wireplan::output::annotated_3mf_bytes(s).context("cannot write the annotated 3MF")?;
        io::write_atomic(path, &bytes)?;
    }
    if let Some(path) = &args.three_mf_core {
        let bytes = wireplan::output::core_3mf_bytes(s).context("cannot write the core 3MF")?;
        io::write_atomic(path, &bytes)?;
    }
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn render_cmd(s: &Schedule, plan: &Path, output: Option<&Path>, colouring: wireplan::output::render::Colouring, azimuth: f64, elevation: f64, size: &str, html: Option<&Path>) -> Result<()> {
    use wireplan::output::render::{self, Colouring, View};
    let (w, h) = size
        .split_once(['x', 'X'])
        .and_then(|(w, h)| Some((w.trim().parse::<u32>().ok()?, h.trim().parse::<u32>().ok()?)))
        .with_context(|| format!("--size {size}: expected WIDTHxHEIGHT, for example 800x600"))?;
    if colouring == Colouring::Compliance {
        // Also without a picture to write: the flag asks for figures the plan must have.
        render::node_compliance(s).with_context(|| format!("{}: cannot colour by compliance", plan.display()))?;
    }
    let view = View { azimuth_deg: azimuth, elevation_deg: elevation, width: w, height: h, colouring };
    if let Some(path) = output {
        let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
        let bytes = match ext.as_deref() {
            Some("svg") => render::render_svg(s, &view).map(String::into_bytes),
            Some("png") => render::render_png(s, &view),
            _ => anyhow::bail!("{}: unknown picture type (use .svg or .png)", path.display()),
        };
        let bytes = bytes.with_context(|| format!("{}: cannot draw", plan.display()))?;
        io::write_atomic(path, &bytes)?;
    }
    if let Some(path) = html {
        let page = render::render_html(s).with_context(|| format!("{}: cannot build the HTML preview", plan.display()))?;
        io::write_atomic(path, page.as_bytes())?;
    }
    Ok(())
}

/// `wireplan compare`: the comparison table (or JSON/CSV) on stdout.
fn compare_cmd(input: &InputArgs, as_json: bool, as_csv: bool, gcode: Option<&Path>, opts: &wireplan::compare::CompareOptions<'_>, write_stl: Option<&Path>) -> Result<ExitCode> {
    use wireplan::compare;
    let l = input.load()?;
    if let Some(path) = write_stl {
        io::write_atomic(path, &wireplan::output::stl_bytes(&l.mesh))?;
    }
    let cura = match gcode {
        Some(path) => {
            let bytes = io::read_bytes(path, &input.limits())?;
            let text = String::from_utf8_lossy(&bytes);
            Some(io::gcode_read::read_gcode(&text, 50_000_000).with_context(|| format!("{}: not readable G-code", path.display()))?)
        }
        None => None,
    };
    let c = compare::compare(&l.mesh, &l.printer, cura.as_ref(), opts).with_context(|| format!("{}: cannot compare", l.name))?;
    if as_json {
        println!("{}", compare::Document { comparison: &c, file: &l.name, cura: cura.as_ref() }.to_json()?);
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

/// Prints the error and the causes its message does not already say.
fn print_error(err: &anyhow::Error) {
    eprintln!("wireplan: error: {err}");
    let mut said = err.to_string();
    for cause in err.chain().skip(1) {
        let text = cause.to_string();
        if !said.contains(&text) {
            eprintln!("  caused by: {text}");
        }
        said = text;
    }
}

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
    if INTERRUPTED.load(Ordering::SeqCst) {
        eprintln!("wireplan: interrupted");
        return ExitCode::from(130);
    }
    match result {
        Ok(code) => code,
        Err(err) => {
            print_error(&err);
            ExitCode::from(2)
        }
    }
}
