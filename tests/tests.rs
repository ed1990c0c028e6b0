//! wireplan's integration tests, built as one binary. Modules:
//! - `common`: the skip switches (`WIREPLAN_SKIP_*`: unset runs, `1` skips and says so,
//!   anything else fails) and `check_plan.py`'s verdict told apart from a crash.
//! - `cli`: the command line on the bundled and shared meshes.
//! - `compare`: baselines, WirePrint-style slicing, CuraEngine WirePrint G-code (needs
//!   CuraEngine and fdmprinter.def.json; see `WIREPLAN_SKIP_CURA`) and `wireplan compare`.
//! - `check`: `wireplan check` on hand-made schedules, one per rule, and the cross-check
//!   with tests/contract/check_plan.py (needs Python 3 with numpy; see `WIREPLAN_PYTHON`).
//! - `outputs`: G-code parsed back through the inverse kinematics, the annotated 3MF round
//!   trip and lib3mf's strict reading of it (needs Python with lib3mf; see
//!   `WIREPLAN_LIB3MF_PYTHON`), SVG/PNG pictures (the nodes coloured by touch compliance
//!   among them), and the HTML preview in headless Chromium (see `WIREPLAN_CHROMIUM`).
//! - `motion`: the moves between strands: their cost against the unsafe moves of before,
//!   the machine's Z limit, no extrusion or turn while travelling.
//! - `plan`: the planner on the paper's figures and every shared mesh, with the contract check.
//! - `properties`: property tests on random grids, lattices and polygon tubes: complete
//!   plans pass `check`, corrupted ones (swap across a collision arc, a step removed, an
//!   orientation moved into the blocked set) fail it.
//! - `prep`: mesh preparation: quads from the triangulated bunny (`info --quads`), faces
//!   from the frame samples and a grid lattice, the fandisk's base flattened and cut, and
//!   plans of prepared meshes.
//! - `readers`: every mesh reader on generated glTF/GLB, 3MF and STL exports of the quad
//!   bunny, on the frame JSON samples, and on the bad inputs in tests/data/bad/ (library
//!   errors and `wireplan info` exit codes); a mutation fuzz that no reader panics.
//! - `recover`: recovery beyond the paper (alternative constraints, edge splitting, `--orient auto`).
//! - `robust`: every bad file through every command (non-zero exit, the file named, no
//!   output left), the resource limits and their flags, glTF buffers only beside the file,
//!   Ctrl-C during the collision stage, and degenerate geometry (duplicate vertices,
//!   zero-area and repeated faces, T-junctions, non-manifold edges, flipped faces,
//!   components off the platform, vertices at the platform tolerance).
//! - `pinned`: the plan JSON of every shared mesh and two frames, and `info`, pinned by hash.
//! - `tidy`: every module opens with `//!`; ARCHITECTURE.md names every top-level module.
//! - `simulate`: `wireplan simulate` on hand-built scenes with exact verdicts, on the
//!   bundled example's G-code corrupted at known lines, against `check`, with other
//!   kinematics, on bad input, and its time estimate.
//! - `stiffness`: the frame analysis of every step against beam theory and OpenSeesPy
//!   (needs Python with openseespy; see `WIREPLAN_OPENSEES_PYTHON`), bad materials,
//!   mechanisms, `check`'s recomputation, `--stiffness off`.
//! - `strips`: the long strips of issue 15 against the paper's: edges per G-code extrusion
//!   start on shared meshes, check, simulate and check_plan.py, the rotation, and
//!   `--strips paper` giving the plans of before.
//! - `slicers`: the annotated and the core 3MF of a shared mesh's plan read by PrusaSlicer
//!   (`prusa-slicer --info` under `xvfb-run`; see `WIREPLAN_SKIP_PRUSASLICER`).
//! - `pictures`: the README's pictures of the bundled example (docs/pictures/) made again
//!   and compared with the committed ones (tools/pictures.sh writes them; Chromium for the
//!   preview frame, see `WIREPLAN_SKIP_CHROMIUM`).
//! - `schema`: `schema/schedule.v1.json`, against which every plan the tests write is validated.

mod common;
mod check;
mod cli;
mod outputs;
mod pinned;
mod compare;
mod motion;
mod plan;
mod properties;
mod prep;
mod readers;
mod recover;
mod robust;
mod schema;
mod simulate;
mod stiffness;
mod strips;
mod slicers;
mod pictures;
mod tidy;
