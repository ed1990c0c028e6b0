//! The printer profile (nozzle, tilt limit, orientation count, kinematics, G-code
//! settings) read from TOML, and the candidate orientation set D built from it.
//! Knows no meshes and plans nothing.

use glam::DVec3;
use serde::{Deserialize, Serialize};

/// The nozzle volume (ARCHITECTURE.md, "Printing frame and nozzle"): a cone from the tip,
/// then the head cylinder.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Nozzle {
    /// Half-angle of the cone at the tip, degrees.
    pub cone_half_angle_deg: f64,
    /// Axial length of the cone, mm.
    pub cone_length_mm: f64,
    /// Radius of the head cylinder above the cone, mm.
    pub head_radius_mm: f64,
    /// Axial height of the head cylinder, mm.
    pub head_height_mm: f64,
    /// Points closer than this to the tip never count as a collision, mm.
    pub tip_clearance_mm: f64,
}

/// Machine kinematics: a vertical head over a platform that tilts (B, about machine Y)
/// and rotates (C, about the platform normal).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Kinematics {
    /// Machine coordinates of the printing-frame origin when B = C = 0, mm.
    pub pivot_mm: [f64; 3],
    /// G-code letter of the tilt axis.
    pub b_axis: String,
    /// G-code letter of the rotary axis.
    pub c_axis: String,
    /// +1 or -1: the sign the firmware gives a positive B.
    pub b_sign: f64,
    /// +1 or -1: the sign the firmware gives a positive C.
    pub c_sign: f64,
    /// Lowest B the machine accepts, degrees.
    pub b_min_deg: f64,
    /// Highest B the machine accepts, degrees.
    pub b_max_deg: f64,
    /// Highest machine Z the tool point (the nozzle tip) can reach, mm: a print whose safe
    /// moves need more is refused, naming the step.
    #[serde(default = "default_z_max_mm")]
    pub z_max_mm: f64,
}

fn default_z_max_mm() -> f64 {
    300.0
}

fn default_rotary_feed() -> f64 {
    3000.0
}

fn default_hotend_c() -> f64 {
    210.0
}

/// Settings of the G-code writer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Gcode {
    /// Filament diameter, mm.
    pub filament_diameter_mm: f64,
    /// Diameter of the extruded strand, mm.
    pub wire_diameter_mm: f64,
    /// Feed while extruding a strand, mm/min.
    pub wire_feed_mm_min: f64,
    /// Feed for travel moves, mm/min.
    pub travel_feed_mm_min: f64,
    /// Feed for platform turns (B and C together), degrees per minute.
    #[serde(default = "default_rotary_feed")]
    pub rotary_feed_deg_min: f64,
    /// Shortest lift along the orientation before a travel, mm (the moves between strands
    /// lift higher where the print is in the way).
    pub lift_mm: f64,
    /// Cooling dwell at the end of each strand, ms.
    pub dwell_ms: f64,
    /// Hotend temperature, °C: the G-code heats to it and waits (`M109`) after the start
    /// block, unless the start block already heats (M104, M109, G10 or M568).
    #[serde(default = "default_hotend_c")]
    pub hotend_temperature_c: f64,
    /// Longest strand the hardware prints reliably, mm (longer ones are warned about).
    pub max_strand_mm: f64,
    /// Lines written before the first move.
    pub start: String,
    /// Lines written after the last move, when the head is above the print and the
    /// platform level again (the planned moves end so). Moves written here are not planned:
    /// `simulate` replays them like any other.
    pub end: String,
}

/// A whole printer profile, as read from TOML and written into every schedule.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Printer {
    /// A name for people and for the schedule's metadata.
    pub name: String,
    /// The nozzle volume.
    pub nozzle: Nozzle,
    /// Largest allowed angle between the orientation and +z, degrees.
    pub max_tilt_deg: f64,
    /// Number of candidate orientations in D.
    pub orientation_count: usize,
    /// Vertices within this height of z = 0 are platform vertices, mm.
    pub platform_tolerance_mm: f64,
    /// Machine axes.
    pub kinematics: Kinematics,
    /// G-code settings.
    pub gcode: Gcode,
    /// The strands' material for the stiffness analysis (`[material]`); PLA when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub material: Option<Material>,
}

/// The `[material]` section: what the strands are made of, for the stiffness analysis.
/// Every key defaults to PLA; the diameter to the wire diameter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Material {
    /// Young's modulus E, MPa.
    pub youngs_modulus_mpa: f64,
    /// Shear modulus G, MPa.
    pub shear_modulus_mpa: f64,
    /// Weight per volume ρg, N/mm³.
    pub weight_n_mm3: f64,
    /// Diameter of the strand's circular section, mm (default `gcode.wire_diameter_mm`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub diameter_mm: Option<f64>,
}

impl Default for Material {
    fn default() -> Material {
        Material {
            youngs_modulus_mpa: crate::stiffness::PLA_YOUNGS_MODULUS_MPA,
            shear_modulus_mpa: crate::stiffness::PLA_SHEAR_MODULUS_MPA,
            weight_n_mm3: crate::stiffness::PLA_WEIGHT_N_MM3,
            diameter_mm: None,
        }
    }
}

/// Why a profile was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
#[allow(missing_docs)] // variant fields are described by the messages
pub enum PrinterError {
    /// The TOML did not parse or had unknown or missing keys.
    #[error("{0}")]
    Toml(String),
    /// A value is outside its meaningful range.
    #[error("`{key}` = {value}: {why}")]
    BadValue { key: &'static str, value: String, why: &'static str },
}

impl Default for Printer {
    fn default() -> Printer {
        Printer {
            name: "default-5dof".to_string(),
            nozzle: Nozzle {
                cone_half_angle_deg: 30.0,
                cone_length_mm: 15.0,
                head_radius_mm: 15.0,
                head_height_mm: 150.0,
                tip_clearance_mm: 1.0,
            },
            max_tilt_deg: 90.0,
            orientation_count: 305,
            platform_tolerance_mm: 0.1,
            kinematics: Kinematics {
                pivot_mm: [0.0, 0.0, 0.0],
                b_axis: "B".to_string(),
                c_axis: "C".to_string(),
                b_sign: 1.0,
                c_sign: 1.0,
                b_min_deg: -90.0,
                b_max_deg: 90.0,
                z_max_mm: default_z_max_mm(),
            },
            gcode: Gcode {
                filament_diameter_mm: 1.75,
                wire_diameter_mm: 0.8,
                wire_feed_mm_min: 300.0,
                travel_feed_mm_min: 3000.0,
                rotary_feed_deg_min: default_rotary_feed(),
                lift_mm: 2.0,
                dwell_ms: 500.0,
                hotend_temperature_c: default_hotend_c(),
                max_strand_mm: 30.0,
                start: "G21 ; millimetres\nG90 ; absolute positions\nM83 ; relative extrusion\nG28 ; home".to_string(),
                end: "M104 S0 ; hotend off\nM84 ; motors off".to_string(),
            },
            material: None,
        }
    }
}

/// The bundled printer presets: (name, what it is). `Printer::preset` gives each profile.
pub const PRESETS: &[(&str, &str)] = &[
    ("default-5dof", "a long-nozzle delta head over a tilt-and-rotate platform, close to the On-the-Fly Print machine (the default)"),
    ("open5x", "Open5x: a Prusa i3 / Voron 0 with a tilting (U) and rotating (V) bed, RepRapFirmware on a Duet, about 125 mm of Z"),
    ("paper-delta", "a delta printer with a tilting and rotating platform raised on its stage, as in the paper and On-the-Fly Print"),
];

impl Printer {
    /// A bundled preset by name (see [`PRESETS`]), or `None`.
    pub fn preset(name: &str) -> Option<Printer> {
        let mut p = Printer::default();
        match name {
            "default-5dof" => {}
            "open5x" => {
                // Open5x's published config.g: tilt axis U (-200..200 degrees), rotating bed
                // V (continuous), origin at the centre of the rotating bed, M669 K0
                // (Cartesian), about 125 mm of Z. The nozzle is an E3D-style hotend under a
                // part-cooling duct: measure yours.
                p.name = "open5x".into();
                p.nozzle = Nozzle { cone_half_angle_deg: 35.0, cone_length_mm: 8.0, head_radius_mm: 22.0, head_height_mm: 100.0, tip_clearance_mm: 1.0 };
                p.kinematics = Kinematics {
                    pivot_mm: [0.0, 0.0, 0.0],
                    b_axis: "U".into(),
                    c_axis: "V".into(),
                    b_sign: 1.0,
                    c_sign: 1.0,
                    b_min_deg: -200.0,
                    b_max_deg: 200.0,
                    z_max_mm: 125.0,
                };
                p.gcode.start = "; RepRapFirmware (Duet), Open5x\nG21 ; millimetres\nG90 ; absolute positions\nM83 ; relative extrusion\nT0 ; select the tool, which M109 heats\nG28 ; home all axes".into();
                p.gcode.end = "M104 S0 ; hotend off\nM84 ; motors off".into();
            }
            "paper-delta" => {
                // A delta head (tall carriage, long nozzle) over a tilt-and-rotate stage whose
                // platform centre sits 40 mm above the delta's bed, which leaves about 260
                // mm of Z above it.
                p.name = "paper-delta".into();
                p.kinematics.pivot_mm = [0.0, 0.0, 40.0];
                p.kinematics.z_max_mm = 300.0;
            }
            _ => return None,
        }
        Some(p)
    }

    /// Parses and validates a TOML profile.
    ///
    /// # Errors
    /// Unknown or missing keys, wrong types, and values out of range, each naming the key.
    pub fn from_toml(text: &str) -> Result<Printer, PrinterError> {
        let p: Printer = toml::from_str(text).map_err(|e| PrinterError::Toml(e.to_string().trim_end().to_string()))?;
        p.validate()?;
        Ok(p)
    }

    /// The profile as TOML, as `wireplan printer --default` prints it.
    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).expect("a profile always serialises")
    }

    /// Checks every value's range.
    ///
    /// # Errors
    /// The first value out of range, naming its key.
    pub fn validate(&self) -> Result<(), PrinterError> {
        fn bad(key: &'static str, value: f64, why: &'static str) -> PrinterError {
            PrinterError::BadValue { key, value: value.to_string(), why }
        }
        let n = &self.nozzle;
        let pos = |key, v: f64| if v.is_finite() && v > 0.0 { Ok(()) } else { Err(bad(key, v, "must be a positive number")) };
        let nonneg = |key, v: f64| if v.is_finite() && v >= 0.0 { Ok(()) } else { Err(bad(key, v, "must be zero or more")) };
        if !(n.cone_half_angle_deg > 0.0 && n.cone_half_angle_deg < 90.0) {
            return Err(bad("nozzle.cone_half_angle_deg", n.cone_half_angle_deg, "must be between 0 and 90 degrees"));
        }
        pos("nozzle.cone_length_mm", n.cone_length_mm)?;
        pos("nozzle.head_radius_mm", n.head_radius_mm)?;
        nonneg("nozzle.head_height_mm", n.head_height_mm)?;
        nonneg("nozzle.tip_clearance_mm", n.tip_clearance_mm)?;
        if n.tip_clearance_mm >= n.cone_length_mm {
            return Err(bad("nozzle.tip_clearance_mm", n.tip_clearance_mm, "must be smaller than the cone length"));
        }
        if !(self.max_tilt_deg >= 0.0 && self.max_tilt_deg <= 90.0) {
            return Err(bad("max_tilt_deg", self.max_tilt_deg, "must be between 0 and 90 degrees"));
        }
        if self.orientation_count == 0 || self.orientation_count > 4096 {
            return Err(bad("orientation_count", self.orientation_count as f64, "must be between 1 and 4096"));
        }
        nonneg("platform_tolerance_mm", self.platform_tolerance_mm)?;
        let k = &self.kinematics;
        for (key, s) in [("kinematics.b_sign", k.b_sign), ("kinematics.c_sign", k.c_sign)] {
            if s != 1.0 && s != -1.0 {
                return Err(bad(key, s, "must be 1 or -1"));
            }
        }
        if k.b_min_deg.partial_cmp(&k.b_max_deg).is_none_or(|o| o == std::cmp::Ordering::Greater) {
            return Err(bad("kinematics.b_min_deg", k.b_min_deg, "must not exceed b_max_deg"));
        }
        pos("kinematics.z_max_mm", k.z_max_mm)?;
        for (key, s) in [("kinematics.b_axis", &k.b_axis), ("kinematics.c_axis", &k.c_axis)] {
            if s.len() != 1 || !s.chars().all(|c| c.is_ascii_uppercase()) || "XYZEFGMNST".contains(s.as_str()) {
                return Err(PrinterError::BadValue { key, value: s.clone(), why: "must be one upper-case axis letter not used by XYZ, E, F or commands" });
            }
        }
        let g = &self.gcode;
        pos("gcode.filament_diameter_mm", g.filament_diameter_mm)?;
        pos("gcode.wire_diameter_mm", g.wire_diameter_mm)?;
        pos("gcode.wire_feed_mm_min", g.wire_feed_mm_min)?;
        pos("gcode.travel_feed_mm_min", g.travel_feed_mm_min)?;
        pos("gcode.rotary_feed_deg_min", g.rotary_feed_deg_min)?;
        nonneg("gcode.lift_mm", g.lift_mm)?;
        nonneg("gcode.dwell_ms", g.dwell_ms)?;
        pos("gcode.max_strand_mm", g.max_strand_mm)?;
        if !(g.hotend_temperature_c.is_finite() && (0.0..=500.0).contains(&g.hotend_temperature_c)) {
            return Err(bad("gcode.hotend_temperature_c", g.hotend_temperature_c, "must be between 0 and 500 °C"));
        }
        if let Some(m) = &self.material {
            pos("material.youngs_modulus_mpa", m.youngs_modulus_mpa)?;
            pos("material.shear_modulus_mpa", m.shear_modulus_mpa)?;
            nonneg("material.weight_n_mm3", m.weight_n_mm3)?;
            if let Some(d) = m.diameter_mm {
                pos("material.diameter_mm", d)?;
            }
        }
        Ok(())
    }

    /// The candidate orientation set D for this profile.
    pub fn orientations(&self) -> Orientations {
        Orientations::new(self.orientation_count, self.max_tilt_deg)
    }
}

/// The candidate orientation set D: unit vectors in the cap tilt ≤ `max_tilt_deg` around +z.
///
/// Built as a Fibonacci spiral uniform in area over the cap, so the set is deterministic
/// and near-uniform. Direction 0 is always +z exactly.
#[derive(Debug, Clone, PartialEq)]
pub struct Orientations {
    dirs: Vec<DVec3>,
    max_tilt_deg: f64,
}

impl Orientations {
    /// `count` directions over the cap of half-angle `max_tilt_deg`.
    pub fn new(count: usize, max_tilt_deg: f64) -> Orientations {
        let count = count.max(1);
        let zmin = max_tilt_deg.to_radians().cos();
        let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
        let mut dirs = Vec::with_capacity(count);
        dirs.push(DVec3::Z);
        // Equal-area rings: z from 1 down to zmin; index i in 1..count takes the middle of
        // its area slice so the pole is not crowded, and the last one reaches the rim.
        for i in 1..count {
            let t = (i as f64 - 0.5 + 0.5 * (i as f64 / (count - 1).max(1) as f64)) / (count as f64 - 0.5);
            let z = 1.0 - (1.0 - zmin) * t.clamp(0.0, 1.0);
            let r = (1.0 - z * z).max(0.0).sqrt();
            let phi = golden * i as f64;
            dirs.push(DVec3::new(r * phi.cos(), r * phi.sin(), z));
        }
        Orientations { dirs, max_tilt_deg }
    }

    /// The directions, index = orientation id.
    pub fn dirs(&self) -> &[DVec3] {
        &self.dirs
    }
    /// Number of directions.
    pub fn len(&self) -> usize {
        self.dirs.len()
    }
    /// Always false: D holds at least +z.
    pub fn is_empty(&self) -> bool {
        self.dirs.is_empty()
    }
    /// The tilt limit the set was built for, degrees.
    pub fn max_tilt_deg(&self) -> f64 {
        self.max_tilt_deg
    }
    /// Largest angle (radians) from any point of the cap to its nearest direction,
    /// estimated on a dense probe grid: the covering radius, a measure of uniformity.
    pub fn covering_radius(&self) -> f64 {
        let zmin = self.max_tilt_deg.to_radians().cos();
        let mut worst: f64 = 0.0;
        let rings = 120;
        for i in 0..=rings {
            let z = 1.0 - (1.0 - zmin) * i as f64 / rings as f64;
            let r = (1.0 - z * z).max(0.0).sqrt();
            let around = ((r * 480.0) as usize).max(1);
            for j in 0..around {
                let phi = std::f64::consts::TAU * j as f64 / around as f64;
                let p = DVec3::new(r * phi.cos(), r * phi.sin(), z);
                let best = self.dirs.iter().map(|d| d.dot(p)).fold(-1.0f64, f64::max);
                worst = worst.max(best.clamp(-1.0, 1.0).acos());
            }
        }
        worst
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_profile_round_trips_through_toml() {
        let p = Printer::default();
        let text = p.to_toml();
        assert_eq!(Printer::from_toml(&text).unwrap(), p);
    }

    #[test]
    fn presets_are_valid_named_and_distinct() {
        let mut seen = Vec::new();
        for (name, what) in PRESETS {
            let p = Printer::preset(name).unwrap_or_else(|| panic!("{name} listed but missing"));
            assert_eq!(&p.name, name);
            p.validate().unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!(Printer::from_toml(&p.to_toml()).unwrap(), p, "{name} round-trips");
            assert!(!what.is_empty());
            // The moves between strands rely on the head covering the cone's rim.
            assert!(p.nozzle.head_radius_mm >= p.nozzle.cone_length_mm * p.nozzle.cone_half_angle_deg.to_radians().tan(), "{name}");
            assert!(!seen.contains(&p), "{name} duplicates another preset");
            seen.push(p);
        }
        assert_eq!(Printer::preset("default-5dof").unwrap(), Printer::default());
        assert!(Printer::preset("no-such-printer").is_none());
        let o = Printer::preset("open5x").unwrap();
        assert_eq!((o.kinematics.b_axis.as_str(), o.kinematics.c_axis.as_str(), o.kinematics.z_max_mm), ("U", "V", 125.0));
    }

    #[test]
    fn profiles_written_before_the_new_keys_still_read() {
        let text = Printer::default().to_toml();
        let old: String = text.lines().filter(|l| !l.starts_with("z_max_mm") && !l.starts_with("rotary_feed_deg_min") && !l.starts_with("hotend_temperature_c")).map(|l| format!("{l}\n")).collect();
        assert_ne!(old, text);
        assert_eq!(Printer::from_toml(&old).unwrap(), Printer::default());
    }

    #[test]
    fn unknown_and_bad_keys_are_named() {
        let text = Printer::default().to_toml().replace("max_tilt_deg = 90.0", "max_tilt_deg = 90.0\nmax_tilt = 3");
        let e = Printer::from_toml(&text).unwrap_err().to_string();
        assert!(e.contains("max_tilt"), "{e}");
        let text = Printer::default().to_toml().replace("cone_half_angle_deg = 30.0", "cone_half_angle_deg = 95.0");
        let e = Printer::from_toml(&text).unwrap_err().to_string();
        assert!(e.contains("nozzle.cone_half_angle_deg"), "{e}");
        let text = Printer::default().to_toml().replace("orientation_count = 305", "orientation_count = \"many\"");
        let e = Printer::from_toml(&text).unwrap_err().to_string();
        assert!(e.contains("orientation_count"), "{e}");
    }

    #[test]
    fn orientation_set_is_deterministic_uniform_and_contains_up() {
        let d = Printer::default().orientations();
        assert_eq!(d.len(), 305);
        assert_eq!(d.dirs()[0], DVec3::Z);
        assert_eq!(d, Printer::default().orientations());
        for w in d.dirs() {
            assert!((w.length() - 1.0).abs() < 1e-12);
            assert!(w.z >= -1e-12, "tilt beyond 90: {w}");
        }
        // Area per direction on the hemisphere is 2π/305; a perfect hexagonal covering
        // would have radius ≈ 0.0905 rad. Require within 1.6x of that.
        let cr = d.covering_radius();
        assert!(cr < 0.145, "covering radius {cr} rad");
        // Nearest-neighbour distances: none collapse.
        let mut min_nn = f64::MAX;
        for (i, a) in d.dirs().iter().enumerate() {
            for b in &d.dirs()[i + 1..] {
                min_nn = min_nn.min(a.dot(*b).clamp(-1.0, 1.0).acos());
            }
        }
        assert!(min_nn > 0.05, "closest pair {min_nn} rad");
        // A narrower cap stays inside it.
        let c = Orientations::new(100, 40.0);
        assert!(c.dirs().iter().all(|w| w.z >= 40f64.to_radians().cos() - 1e-12));
    }
}
