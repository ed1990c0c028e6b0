//! The command line's flags (clap): the commands, their arguments and the value parsers,
//! turned into library options here and nowhere else. Part of the binary, not the
//! library; runs no command.

use std::path::PathBuf;

use anyhow::Result;
use clap::builder::{PossibleValuesParser, TypedValueParser};
use clap::{Args, Parser, Subcommand};

use wireplan::collide::{GraphCache, Method};
use wireplan::generate::Example;
use wireplan::io::{self, ReadLimits};
use wireplan::pipeline::{self, Input, LoadOptions, Loaded};
use wireplan::{Printer, UpAxis};

use crate::cli::progress::ProgressMode;

#[derive(Parser)]
#[command(name = "wireplan", version, about = "Plan wireframe prints for 5-axis printers", long_about = LONG_ABOUT)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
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

// Parsed once per run: the size of the largest variant (`plan`'s many flags) costs nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Subcommand)]
pub enum Command {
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
        #[arg(long, value_name = "FIELD", default_value = "height")]
        field: wireplan::plan::Field,
        /// Add per-stage timings to the schedule's stats (the JSON then differs run to run).
        #[arg(long)]
        timings: bool,
        /// How strips are built: `long` (strips run on across the edge sets and contour
        /// steps, one platform pose per strip, then strips moved to go on from one another
        /// where that saves extrusion starts) or `paper` (greedy strips inside each of E0,
        /// E1, E2, as in section 5.3).
        #[arg(long, value_name = "RULE", default_value = "long", value_parser = ["long", "paper"])]
        strips: String,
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
    /// Replay a plan's G-code as the machine moves and report every move that hits a
    /// printed strand or the platform. Exit 0 when no move collides, 1 when one does, 2
    /// when the G-code or the plan is refused.
    ///
    /// Each motion line is one move, interpolated linearly in X Y Z B C (as firmware
    /// without tool-centre-point control moves), its kind read from the motion itself:
    /// extrude (E > 0), turn (B or C changes), lift (Z up only), approach (ends where the
    /// next strand starts, or Z down only), travel. Extruding move k must draw step k of
    /// the plan (both ends within 0.02 mm in the model frame). Strands are tested exactly
    /// against `check`'s nozzle; turns are sampled soundly (no penetration deeper than
    /// 0.01 mm is missed). Around the vertex being left and the one being approached the
    /// tip-clearance ball is excused. The report also gives the lift, travel, rotation and
    /// the estimated time from the feeds and dwells.
    ///
    /// Example: wireplan plan model.obj -o p.json --gcode p.gcode && wireplan simulate
    /// p.gcode --plan p.json
    Simulate(SimulateArgs),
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
    /// Draw a plan: the print order (the paper's Figure 10), the peeling levels (Figure 6)
    /// or the nodes' touch compliance as SVG or PNG, and/or the HTML preview that plays the
    /// order.
    Render {
        /// The schedule: JSON or an annotated 3MF.
        plan: PathBuf,
        /// Picture to write: .svg or .png.
        #[arg(short, long, value_name = "FILE", required_unless_present = "html")]
        output: Option<PathBuf>,
        /// Colour by peeling level instead of print order.
        #[arg(long)]
        levels: bool,
        /// Colour the nodes by touch compliance instead: a dot on every node a step presses
        /// (its largest start/end compliance of the plan's `stiffness`, which `plan
        /// --stiffness report|order` writes), blue at 0 mm/N to red at the plan's p95 touch
        /// compliance and above, linear; strands thin in print-order grey. Refused for a
        /// plan without `stiffness`.
        #[arg(long, conflicts_with = "levels")]
        compliance: bool,
        /// Camera azimuth about +z from +x, degrees.
        #[arg(long, value_name = "DEG", default_value_t = 30.0, allow_hyphen_values = true)]
        azimuth: f64,
        /// Camera elevation above the platform, degrees.
        #[arg(long, value_name = "DEG", default_value_t = 20.0, allow_hyphen_values = true)]
        elevation: f64,
        /// Picture size in pixels, WIDTHxHEIGHT.
        #[arg(long, value_name = "WxH", default_value = "800x600")]
        size: String,
        /// Also write the HTML preview here (with a checkbox that colours the nodes by touch
        /// compliance when the plan has `stiffness`).
        #[arg(long, value_name = "FILE")]
        html: Option<PathBuf>,
    },
    /// Write a generated example mesh as OBJ (+z up, mm): the paper's figures and test shapes.
    Example {
        /// tetrahedron (Figure 5), cube-hole (Figure 11), woven-sticks (Figure 7),
        /// quad-sphere.
        #[arg(value_parser = PossibleValuesParser::new(Example::NAMES).try_map(|s| s.parse::<Example>()))]
        name: Example,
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
        #[command(flatten)]
        cache: GraphCacheArgs,
    },
    /// Print a printer profile (TOML): the built-in default, a bundled preset, or a file
    /// validated; or list the presets. Any of them can be given to `--printer` by name.
    ///
    /// Example: wireplan printer --show open5x > my5x.toml, edit it, then plan with
    /// --printer my5x.toml (or --printer open5x as it is).
    #[command(group = clap::ArgGroup::new("profile").required(true))]
    Printer {
        /// Print the built-in default profile (the preset default-5dof).
        #[arg(long, group = "profile")]
        default: bool,
        /// Validate and print this profile instead.
        #[arg(long, value_name = "FILE", group = "profile")]
        check: Option<PathBuf>,
        /// List the bundled presets, a line each: name and what it is.
        #[arg(long, group = "profile")]
        list: bool,
        /// Print a bundled preset as TOML, to edit.
        #[arg(long, value_name = "NAME", group = "profile")]
        show: Option<String>,
    },
}

/// The stiffness analysis of `plan` (issue 16).
#[derive(Args, Clone)]
pub struct StiffnessArgs {
    /// `off`: no analysis (the plan as before); `report`: every step's self-weight
    /// deflection and touch compliance in the schedule's `stiffness`; `order`: the same
    /// figures, and each strip's orientations chosen from the same open sets with every
    /// touch's compliance along −orientation priced in (the order is unchanged).
    #[arg(long, value_name = "MODE", default_value = "off", value_parser = ["off", "report", "order"])]
    pub stiffness: String,
    /// Warn about steps whose touch compliance exceeds X mm/N (a `touch-compliance`
    /// warning in the schedule); with `order`, such touches are also avoided where the
    /// constraints allow.
    #[arg(long, value_name = "X")]
    pub max_touch_compliance: Option<f64>,
}

/// `wireplan simulate`'s flags.
#[derive(Args, Clone)]
pub struct SimulateArgs {
    /// The G-code, as `wireplan gcode` or `plan --gcode` wrote it.
    pub gcode: PathBuf,
    /// The plan it was written from: schedule JSON or an annotated 3MF.
    #[arg(long, value_name = "FILE")]
    pub plan: PathBuf,
    /// Print the report as JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

#[derive(Args, Clone)]
pub struct InputArgs {
    /// Mesh file: .obj, .gltf/.glb, .3mf, .stl or a spatial-extrusion frame .json.
    pub file: Option<PathBuf>,
    /// Which axis of the file points up (+x, -x, +y, -y, +z, -z). Default: +y for OBJ and
    /// glTF, +z for 3MF, STL and frame JSON.
    #[arg(long, value_name = "AXIS", allow_hyphen_values = true)]
    pub up: Option<UpAxis>,
    /// Scale the model uniformly so it is this tall, mm. Default: keep the file's units
    /// (glTF metres and 3MF units converted to mm). The bundled mesh defaults to 80.
    #[arg(long, value_name = "MM")]
    pub height: Option<f64>,
    /// Printer profile: a TOML file or a bundled preset's name (`wireplan printer --list`).
    /// Default: the built-in profile (`wireplan printer --default`).
    #[arg(long, value_name = "FILE|PRESET")]
    pub printer: Option<PathBuf>,
    /// No progress bars or summaries on stderr.
    #[arg(short, long)]
    pub quiet: bool,
    /// How the long stages report progress on stderr: `bar` (on a terminal, after a
    /// second) or `json` (one line per update, `{"stage":S,"done":D,"total":T}`, also when
    /// stderr is not a terminal and with --quiet; for programs that run wireplan).
    #[arg(long, value_name = "MODE", value_enum, default_value_t = ProgressMode::Bar)]
    pub progress: ProgressMode,
    /// Refuse input files larger than this, MiB.
    #[arg(long, value_name = "MIB", default_value_t = 512)]
    pub max_file_mb: u64,
    /// Refuse meshes with more vertices than this.
    #[arg(long, value_name = "N", default_value_t = 5_000_000)]
    pub max_vertices: usize,
    /// Refuse meshes with more edges than this (after welding).
    #[arg(long, value_name = "N", default_value_t = 15_000_000)]
    pub max_edges: usize,
    /// Refuse 3MF zip entries that decompress to more than this, MiB.
    #[arg(long, value_name = "MIB", default_value_t = 1024)]
    pub max_entry_mb: u64,
    /// Refuse XML nested deeper than this many elements (3MF).
    #[arg(long, value_name = "N", default_value_t = 64)]
    pub max_xml_depth: usize,
    /// Pair triangles back into quads where they form well-shaped quads (triangulated
    /// quad meshes from glTF, STL or 3MF); the shared diagonals are not printed.
    #[arg(long)]
    pub quads: bool,
    /// Turn short cycles of free edges (frame JSON, beam lattices, OBJ lines) into faces.
    #[arg(long)]
    pub faces_from_edges: bool,
    /// Move vertices within MM of the lowest point down onto the platform (after placement).
    #[arg(long, value_name = "MM")]
    pub flatten_base: Option<f64>,
    /// Cut the placed model MM above its lowest point, close the cut with platform edges,
    /// and rest it on the cut (before --flatten-base, when both are given).
    #[arg(long, value_name = "MM")]
    pub cut_base: Option<f64>,
}

impl InputArgs {
    /// Loads the profile, then the mesh (the bundled one without a file).
    pub fn load(&self) -> Result<Loaded> {
        let printer = match &self.printer {
            Some(p) => io::read_printer(p)?,
            None => Printer::default(),
        };
        let prep = wireplan::prep::PrepOptions {
            quads: self.quads.then(Default::default),
            faces: self.faces_from_edges.then(Default::default),
            cut_base_mm: self.cut_base,
            flatten_base_mm: self.flatten_base,
        };
        let opts = LoadOptions { printer, limits: self.limits(), up: self.up, height_mm: self.height, prep };
        Ok(pipeline::load(self.file.as_deref().map_or(Input::Bundled, Input::File), &opts)?)
    }

    pub fn limits(&self) -> ReadLimits {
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
pub struct ThreeMfArgs {
    /// Write the annotated 3MF (beam lattice in print order, schedule embedded) here.
    #[arg(long = "3mf", value_name = "FILE")]
    pub three_mf: Option<PathBuf>,
    /// Write a plain core 3MF of the faces (triangles only, for slicers) here.
    #[arg(long = "3mf-core", value_name = "FILE")]
    pub three_mf_core: Option<PathBuf>,
}

/// Outputs `plan` writes besides the schedule JSON.
#[derive(Args, Clone, Default)]
pub struct OutputArgs {
    /// Also write the G-code here.
    #[arg(long, value_name = "FILE")]
    pub gcode: Option<PathBuf>,
    #[command(flatten)]
    pub threemf: ThreeMfArgs,
    /// Also write the HTML preview here.
    #[arg(long, value_name = "FILE")]
    pub html: Option<PathBuf>,
}

#[derive(Args, Clone)]
pub struct MethodArgs {
    /// Collision detection: `exact` (default) or `sampled` (the paper's method, tip
    /// sampled along each edge; for comparison).
    #[arg(long, value_name = "METHOD", default_value = "exact", value_parser = PossibleValuesParser::new(["exact", "sampled"]).try_map(|s| s.parse::<Method>()))]
    pub method: Method,
    /// Tip samples per edge for `--method sampled`.
    #[arg(long, value_name = "N", default_value_t = 3)]
    pub samples: usize,
    #[command(flatten)]
    pub cache: GraphCacheArgs,
}

#[derive(Args, Clone)]
pub struct GraphCacheArgs {
    /// Keep collision graphs in this folder and reuse them: planning the same placed mesh
    /// again with the same printer nozzle and orientations (whatever the strips, field,
    /// stiffness or output options) reads its graph instead of building it. The plan is
    /// the same either way. Off by default; the Blender add-on uses it.
    #[arg(long, value_name = "DIR")]
    pub graph_cache: Option<PathBuf>,
    /// Keep the --graph-cache folder under this size, removing the least recently used
    /// graphs first; a larger graph is not cached, MiB.
    #[arg(long, value_name = "MIB", default_value_t = 2048, requires = "graph_cache")]
    pub graph_cache_mb: u64,
}

impl GraphCacheArgs {
    /// The graph cache asked for, if any.
    pub fn graph_cache(&self) -> Option<GraphCache> {
        self.graph_cache.as_ref().map(|d| GraphCache::new(d, self.graph_cache_mb.saturating_mul(1 << 20)))
    }
}

impl MethodArgs {
    pub fn method(&self) -> Method {
        self.method.with_samples(self.samples)
    }
}

#[derive(Args, Clone)]
pub struct RecoveryArgs {
    /// Plan exactly as the paper does: no alternative constraint choices and no edge
    /// splitting when the plan is stuck or infeasible.
    #[arg(long)]
    pub no_recovery: bool,
    /// `auto`: when the model as placed does not plan complete, try its stable resting
    /// orientations (largest contact first) until one does; the rotation is written into
    /// every output. `keep` (default): plan the model as placed.
    #[arg(long, value_name = "MODE", default_value = "keep", value_parser = ["keep", "auto"])]
    pub orient: String,
}
