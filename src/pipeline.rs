//! The stages before the collision graph as one call, [`load`]: read → validate →
//! connectivity preparation → placement → grounded-vertex warnings → base preparation →
//! the mesh that recovery places again. Then [`plan`]: recovery's planning with the
//! provenance (source, placement, warnings, preparation) written into the schedule, and
//! the default output names. The CLI, the benches and the fuzz targets all load through
//! here. Reads files only through `io`; parses no flags, prints nothing, writes nothing.

use std::path::{Path, PathBuf};

use glam::DMat3;

use crate::collide::CollideOptions;
use crate::io::{self, Format, ReadError, ReadLimits};
use crate::mesh::{MeshError, RawMesh, Warning, WarningKind, WireMesh};
use crate::place::{self, PlaceError, PlaceOptions, Placement, UpAxis};
use crate::plan::PlanOptions;
use crate::prep::{self, PrepError, PrepOptions, PrepReport};
use crate::printer::Printer;
use crate::recover::{self, RecoverError, RecoverOptions, Recovered};

/// The mesh planned when no input is given: a pure-quad Stanford bunny (Instant Meshes
/// remesh; Stanford 3D Scanning Repository, research use with acknowledgement; see
/// tests/data/meshes/LICENSES.md).
pub const BUNDLED_MESH: &[u8] = include_bytes!("../tests/data/meshes/bunny_quad_im60.obj");
/// The name the bundled mesh goes by in messages and in the schedule's `source`.
pub const BUNDLED_NAME: &str = "bundled:bunny_quad_im60.obj";
/// The height the bundled mesh is scaled to unless another is asked for, mm.
pub const BUNDLED_HEIGHT_MM: f64 = 80.0;

/// Where the mesh comes from.
#[derive(Debug, Clone)]
pub enum Input<'a> {
    /// A mesh file of any format [`io::read_mesh`] reads.
    File(&'a Path),
    /// A mesh file's bytes already in memory; `path` names it (and locates glTF buffers).
    Bytes {
        /// The file's content.
        bytes: &'a [u8],
        /// Its name.
        path: &'a Path,
    },
    /// A mesh built in memory (generated), named `name`, +z up unless
    /// [`LoadOptions::up`] says otherwise; reported as format `obj`.
    Raw {
        /// The mesh.
        mesh: RawMesh,
        /// Its name in messages and in `source`.
        name: String,
    },
    /// [`BUNDLED_MESH`], at [`BUNDLED_HEIGHT_MM`] unless a height is given.
    Bundled,
}

/// How to load: the profile, the read limits, placement and preparation.
#[derive(Debug, Clone, Default)]
pub struct LoadOptions {
    /// The printer profile (its platform tolerance judges grounded vertices).
    pub printer: Printer,
    /// Limits against hostile files; `max_edges` is checked after welding.
    pub limits: ReadLimits,
    /// Which axis of the file points up; `None`: the format's default.
    pub up: Option<UpAxis>,
    /// Scale the model to this height, mm; `None`: keep the file's units.
    pub height_mm: Option<f64>,
    /// Preparation steps.
    pub prep: PrepOptions,
}

/// A mesh read, validated, prepared and placed, with where it came from.
#[derive(Debug, Clone)]
pub struct Loaded {
    /// The file name (or [`BUNDLED_NAME`], or the generated mesh's name).
    pub name: String,
    /// The format it was read as (`Obj` for generated meshes).
    pub format: Format,
    /// What recovery places (again, for `--orient auto`): the validated mesh before
    /// placement or, after base preparation, the prepared placed mesh.
    pub unplaced: WireMesh,
    /// How recovery places `unplaced` (the identity after base preparation).
    pub place_opts: PlaceOptions,
    /// The placed (and prepared) mesh, printing frame, mm.
    pub mesh: WireMesh,
    /// How it was placed.
    pub placement: Placement,
    /// The profile.
    pub printer: Printer,
    /// What validation, placement and preparation dropped or changed, then the
    /// preparation summaries (see [`WarningKind::is_note`]).
    pub warnings: Vec<Warning>,
    /// What preparation did.
    pub prep: PrepReport,
}

/// Why a mesh could not be loaded. The messages name the file; the stage's own error
/// is the source.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LoadError {
    /// Reading the file (or a limit).
    #[error(transparent)]
    Read(#[from] ReadError),
    /// The mesh read is not a valid wire mesh.
    #[error("{name}: invalid mesh")]
    Mesh {
        /// The file.
        name: String,
        /// Why.
        #[source]
        source: MeshError,
    },
    /// Quad or face recovery failed.
    #[error("{name}: cannot prepare the mesh")]
    Prep {
        /// The file.
        name: String,
        /// Why.
        #[source]
        source: PrepError,
    },
    /// Placement failed.
    #[error("{name}: cannot place the model")]
    Place {
        /// The file.
        name: String,
        /// Why.
        #[source]
        source: PlaceError,
    },
    /// Cutting or flattening the base failed.
    #[error("{name}: cannot prepare the base")]
    Base {
        /// The file.
        name: String,
        /// Why.
        #[source]
        source: PrepError,
    },
}

/// Reads, validates, prepares and places a mesh.
///
/// # Errors
/// The first stage that fails, naming the file.
pub fn load(input: Input<'_>, opts: &LoadOptions) -> Result<Loaded, LoadError> {
    let limits = &opts.limits;
    // Files follow their format's up-axis convention; a generated mesh is +z up.
    let (name, raw, format, default_up, default_height) = match input {
        Input::File(path) => {
            let (raw, format) = io::read_mesh(path, limits)?;
            (path.display().to_string(), raw, format, format.default_up(), None)
        }
        Input::Bytes { bytes, path } => {
            let (raw, format) = io::read_mesh_bytes(bytes, path, limits)?;
            (path.display().to_string(), raw, format, format.default_up(), None)
        }
        Input::Raw { mesh, name } => (name, mesh, Format::Obj, UpAxis::PosZ, None),
        Input::Bundled => {
            let (raw, format) = io::read_mesh_bytes(BUNDLED_MESH, Path::new(BUNDLED_NAME), limits)?;
            (BUNDLED_NAME.to_string(), raw, format, format.default_up(), Some(BUNDLED_HEIGHT_MM))
        }
    };
    let unit_mm = raw.unit_mm.unwrap_or(1.0);
    let (mesh, mut warnings) = WireMesh::try_new(raw).map_err(|source| LoadError::Mesh { name: name.clone(), source })?;
    limits.check_edges(mesh.edges().len(), Path::new(&name))?;
    let (mesh, prep) = prep::prepare_connectivity(&mesh, &opts.prep).map_err(|source| LoadError::Prep { name: name.clone(), source })?;
    let place_opts = PlaceOptions { up: opts.up.unwrap_or(default_up), extra_rotation: DMat3::IDENTITY, unit_mm, height_mm: opts.height_mm.or(default_height) };
    let (placed, placement) = place::place(&mesh, &place_opts).map_err(|source| LoadError::Place { name: name.clone(), source })?;
    warnings.extend(grounded_warnings(&placed, &placement, &opts.printer));
    let base_prep = opts.prep.cut_base_mm.is_some() || opts.prep.flatten_base_mm.is_some();
    let (placed, placement, prep) = prep::prepare_base(&placed, &placement, &opts.prep, prep).map_err(|source| LoadError::Base { name: name.clone(), source })?;
    warnings.extend(prep.summary());
    // Recovery may place the model again (`--orient auto`). After base preparation the
    // prepared, placed mesh is what it starts from (placing it again is the identity).
    let (unplaced, place_opts) = if base_prep {
        (placed.clone(), PlaceOptions { up: UpAxis::PosZ, extra_rotation: DMat3::IDENTITY, unit_mm: 1.0, height_mm: None })
    } else {
        (mesh, place_opts)
    };
    Ok(Loaded { name, format, unplaced, place_opts, mesh: placed, placement, printer: opts.printer.clone(), warnings, prep })
}

/// The warnings about vertices the source marks as resting on the platform: those put
/// onto it by placement, and those too far above it to be.
fn grounded_warnings(placed: &WireMesh, placement: &Placement, printer: &Printer) -> Vec<Warning> {
    let mut out = Vec::new();
    let (snapped, lift) = placement.grounded_snapped;
    if snapped > 0 {
        out.push(Warning {
            kind: WarningKind::GroundedSnapped,
            message: format!("{snapped} grounded vertices put onto the platform (lifted by up to {lift:.3} mm)"),
        });
    }
    let above = place::grounded_above_platform(placed, printer.platform_tolerance_mm);
    if let Some(&v) = above.first() {
        let which = if above.len() == 1 { "1 vertex marked grounded lies".to_string() } else { format!("{} vertices marked grounded lie", above.len()) };
        let message = format!(
            "{which} more than {} mm above the platform once placed, too far to be put onto it (vertex {v} at z = {:.3} mm): not treated as resting on it",
            crate::tolerance::GROUNDED_SNAP_MM,
            placed.vertices()[v].z
        );
        out.push(Warning { kind: WarningKind::GroundedAbovePlatform, message });
    }
    out
}

/// Plans a loaded mesh with recovery ([`recover::plan_recovering`]) and writes the
/// provenance into the schedule: the source name, the placement used, the warnings and,
/// when a step ran, the preparation report.
///
/// # Errors
/// As [`recover::plan_recovering`]: placement errors and interruption.
pub fn plan(loaded: &Loaded, popts: &PlanOptions, ropts: &RecoverOptions, copts: &CollideOptions<'_>) -> Result<Recovered, RecoverError> {
    let mut rec = recover::plan_recovering(&loaded.unplaced, &loaded.place_opts, &loaded.printer, popts, ropts, copts)?;
    let s = &mut rec.schedule;
    s.source = Some(loaded.name.clone());
    s.placement = Some(rec.placement.clone());
    s.warnings = Some(loaded.warnings.clone());
    if !loaded.prep.is_empty() {
        s.prep = Some(loaded.prep.clone());
    }
    Ok(rec)
}

/// Where `wireplan plan` writes the schedule when not told: `out/<stem>.plan.json`, the
/// stem of the input's file name (`model` when it has none).
pub fn default_plan_path(name: &str) -> PathBuf {
    let stem = Path::new(name.trim_start_matches("bundled:")).file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "model".into());
    PathBuf::from("out").join(format!("{stem}.plan.json"))
}

/// The outputs written beside a schedule when the bundled mesh is planned, to show what
/// wireplan makes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Companions {
    /// The G-code.
    pub gcode: PathBuf,
    /// The annotated 3MF.
    pub three_mf: PathBuf,
    /// The HTML preview.
    pub html: PathBuf,
    /// The print-order picture (SVG).
    pub order_svg: PathBuf,
}

/// The companion outputs of the schedule at `plan_json`: the same stem (without
/// `.plan.json` or `.json`) with `.gcode`, `.3mf`, `.html` and `.order.svg`.
pub fn companion_paths(plan_json: &Path) -> Companions {
    let name = plan_json.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "plan".into());
    let stem = name.strip_suffix(".plan.json").or_else(|| name.strip_suffix(".json")).unwrap_or(&name).to_string();
    let with = |ext: &str| plan_json.with_file_name(format!("{stem}{ext}"));
    Companions { gcode: with(".gcode"), three_mf: with(".3mf"), html: with(".html"), order_svg: with(".order.svg") }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_names_follow_the_input() {
        assert_eq!(default_plan_path(BUNDLED_NAME), PathBuf::from("out/bunny_quad_im60.plan.json"));
        assert_eq!(default_plan_path("a/b/fandisk.obj"), PathBuf::from("out/fandisk.plan.json"));
        assert_eq!(default_plan_path(""), PathBuf::from("out/model.plan.json"));
        let c = companion_paths(Path::new("out/x.plan.json"));
        assert_eq!(c.gcode, PathBuf::from("out/x.gcode"));
        assert_eq!(c.order_svg, PathBuf::from("out/x.order.svg"));
        assert_eq!(companion_paths(Path::new("y.json")).three_mf, PathBuf::from("y.3mf"));
    }

    #[test]
    fn generated_meshes_load_with_z_up() {
        let l = load(Input::Raw { mesh: crate::generate::tetrahedron(30.0), name: "generated:tetrahedron".into() }, &LoadOptions::default()).unwrap();
        assert_eq!(l.placement.up, UpAxis::PosZ);
        assert_eq!(l.mesh.edges().len(), 6);
        assert!(l.warnings.is_empty());
    }

    #[test]
    fn the_bundled_mesh_is_80_mm_tall() {
        let l = load(Input::Bundled, &LoadOptions::default()).unwrap();
        assert!((l.placement.size_mm[2] - BUNDLED_HEIGHT_MM).abs() < 1e-9);
        assert_eq!(l.name, BUNDLED_NAME);
    }
}
