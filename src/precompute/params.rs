//! The parameters that change the tables: the texture size, the number of levels and the
//! tangent rule, as `--tangents` takes it, the cache key holds it and the file header codes it.

use glam::DVec3;

/// How tangent frames are chosen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TangentRule {
    /// The paper's: Gram–Schmidt of a fixed vector against N.
    Paper,
    /// The reference code's: area-weighted face tangents per vertex, interpolated.
    Vertex,
    /// The smoothest unit field (Knöppel et al. 2013, n = 1) on the vertices, interpolated;
    /// pulled towards least-curvature directions with `curvature_weight` (0: none).
    Smooth { curvature_weight: f64 },
    /// A world direction (unit) projected into each tangent plane, with a continuous fallback
    /// where it is nearly normal ([`super::frames::direction_tangent`]).
    Direction([f64; 3]),
}

impl TangentRule {
    /// The rule's kind (`paper`, `vertex`, `smooth`, `direction`).
    pub fn name(self) -> &'static str {
        match self {
            TangentRule::Paper => "paper",
            TangentRule::Vertex => "vertex",
            TangentRule::Smooth { .. } => "smooth",
            TangentRule::Direction(_) => "direction",
        }
    }
    /// The rule with its parameters, as `--tangents` takes it and the cache key and meta hold it:
    /// `paper`, `vertex`, `smooth`, `smooth:curvature=W`, `direction:X,Y,Z` (unit, as parsed).
    pub fn spec(self) -> String {
        match self {
            TangentRule::Smooth { curvature_weight } if curvature_weight != 0.0 => format!("smooth:curvature={curvature_weight}"),
            TangentRule::Direction([x, y, z]) => format!("direction:{x},{y},{z}"),
            r => r.name().to_string(),
        }
    }
    /// The kind's code in the file header (parameters are in the `meta` section).
    pub fn code(self) -> u32 {
        match self {
            TangentRule::Paper => 0,
            TangentRule::Vertex => 1,
            TangentRule::Smooth { .. } => 2,
            TangentRule::Direction(_) => 3,
        }
    }
    /// The kind of a header code, with default parameters (the file's `meta` has the real ones).
    pub fn from_code(c: u32) -> Option<Self> {
        match c {
            0 => Some(TangentRule::Paper),
            1 => Some(TangentRule::Vertex),
            2 => Some(TangentRule::Smooth { curvature_weight: 0.0 }),
            3 => Some(TangentRule::Direction([0.0; 3])),
            _ => None,
        }
    }
    pub fn parse(s: &str) -> Option<Self> {
        Self::parse_spec(s).ok()
    }
    /// Parse a [`TangentRule::spec`]; the message says what is wrong.
    pub fn parse_spec(s: &str) -> std::result::Result<Self, String> {
        let bad = || format!("unknown tangent rule {s:?} (paper, vertex, smooth, smooth:curvature=W, direction:X,Y,Z)");
        match s {
            "paper" => return Ok(TangentRule::Paper),
            "vertex" => return Ok(TangentRule::Vertex),
            "smooth" => return Ok(TangentRule::Smooth { curvature_weight: 0.0 }),
            _ => {}
        }
        if let Some(w) = s.strip_prefix("smooth:curvature=") {
            let w: f64 = w.trim().parse().map_err(|_| bad())?;
            if !(w.is_finite() && w >= 0.0) {
                return Err(format!("tangent curvature weight {w} must be finite and >= 0"));
            }
            return Ok(TangentRule::Smooth { curvature_weight: w });
        }
        if let Some(d) = s.strip_prefix("direction:") {
            let v: Vec<f64> = d.split(',').map(|x| x.trim().parse::<f64>()).collect::<std::result::Result<_, _>>().map_err(|_| bad())?;
            let v = match v.as_slice() {
                &[x, y, z] => DVec3::new(x, y, z),
                _ => return Err(format!("direction {d:?} needs three comma-separated numbers X,Y,Z")),
            };
            return match v.try_normalize() {
                Some(u) if v.is_finite() => Ok(TangentRule::Direction(u.to_array())),
                _ => Err(format!("direction {d:?} must be finite and non-zero")),
            };
        }
        Err(bad())
    }
}

impl Default for TangentRule {
    /// `precompute`'s default: the smoothest field. The paper's fixed-vector rule turns frames by
    /// up to 180° across sharp creases (where N passes near ±x), and the texture shows the jump
    /// at every seam on them (fandisk at 256²: seam ratio 1.117 with `paper`, 0.984 with
    /// `smooth`; README, docs/tangents.md); `--tangents paper` keeps the paper's rule.
    fn default() -> Self {
        TangentRule::Smooth { curvature_weight: 0.0 }
    }
}

/// Every parameter that changes the tables.
#[derive(Clone, Debug, PartialEq)]
pub struct Params {
    pub width: u32,
    pub height: u32,
    pub levels: usize,
    pub tangents: TangentRule,
}
