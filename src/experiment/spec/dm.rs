//! `[corrector] layout`: where a DM's actuators sit (issue 40). `"fried"` is the Cartesian DM on
//! the lenslet corners; `"triangular"`, `"m4-like"` and `{ file = "actuators.npy" }` are lattice
//! mirrors (`correct::dm::LatticeDm`), with `pitch_m`, `rotation_deg`, `margin_pitches`,
//! `slave_seams` and `stitch_petals` beside `coupling` (held fixed across layouts, at each
//! layout's own nearest-neighbour pitch).

use crate::correct::dm::ActuatorLayout;
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::path::Path;
use std::sync::Arc;

/// Where the actuators sit.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum LayoutSpec {
    /// `(nL + 1)²` actuators on the lenslet corners (the default).
    #[default]
    Fried,
    /// A triangular lattice (one row along `rotation_deg`).
    Triangular,
    /// Six 60° petals of a triangular lattice mirrored at the seams (ELT M4-like).
    M4Like,
    /// Positions `(x, y)` in metres about the pupil centre, an `N × 2` `.npy` file.
    File {
        /// The path as written in the experiment file.
        file: String,
        /// The positions, set by [`load_actuator_file`].
        positions: Option<Arc<Vec<(f64, f64)>>>,
        /// A digest of the file's bytes (a changed file is a new job).
        digest: String,
    },
}

impl LayoutSpec {
    /// The Fried default.
    pub fn is_fried(&self) -> bool {
        *self == LayoutSpec::Fried
    }

    /// The lattice of this layout at `pitch_m` and `rotation_deg` (`None` for Fried).
    pub fn lattice(&self, pitch_m: f64, rotation_deg: f64) -> Option<ActuatorLayout> {
        match self {
            LayoutSpec::Fried => None,
            LayoutSpec::Triangular => Some(ActuatorLayout::Triangular {
                pitch_m,
                rotation_deg,
            }),
            LayoutSpec::M4Like => Some(ActuatorLayout::M4Like {
                pitch_m,
                rotation_deg,
            }),
            LayoutSpec::File { positions, .. } => Some(ActuatorLayout::Positions {
                positions_m: positions.clone().unwrap_or_default(),
                pitch_m,
            }),
        }
    }
}

const NAMES: &str = "\"fried\", \"triangular\", \"m4-like\" or { file = \"actuators.npy\" }";

impl Serialize for LayoutSpec {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        match self {
            LayoutSpec::Fried => s.serialize_str("fried"),
            LayoutSpec::Triangular => s.serialize_str("triangular"),
            LayoutSpec::M4Like => s.serialize_str("m4-like"),
            LayoutSpec::File { file, digest, .. } => {
                let mut m = s.serialize_map(Some(2))?;
                m.serialize_entry("file", file)?;
                m.serialize_entry("digest", digest)?;
                m.end()
            }
        }
    }
}

impl<'de> Deserialize<'de> for LayoutSpec {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Raw {
            Name(String),
            File {
                file: String,
                #[serde(default)]
                digest: String,
            },
        }
        let raw = Raw::deserialize(d)
            .map_err(|_| serde::de::Error::custom(format!("layout must be {NAMES}")))?;
        match raw {
            Raw::Name(n) => match n.as_str() {
                "fried" => Ok(LayoutSpec::Fried),
                "triangular" => Ok(LayoutSpec::Triangular),
                "m4-like" => Ok(LayoutSpec::M4Like),
                other => Err(serde::de::Error::custom(format!(
                    "unknown layout \"{other}\": expected {NAMES}"
                ))),
            },
            Raw::File { file, digest } => Ok(LayoutSpec::File {
                file,
                positions: None,
                digest,
            }),
        }
    }
}

/// Largest actuator file read, bytes.
const MAX_ACTUATOR_BYTES: u64 = 1 << 24;

/// Reads the positions of a `layout = { file = … }` (path relative to the experiment file's
/// folder) into the layout, with a digest of the bytes: an `N × 2` array of metres.
pub fn load_actuator_file(layout: &mut LayoutSpec, experiment_file: &str) -> Result<(), String> {
    let LayoutSpec::File { file, .. } = layout else {
        return Ok(());
    };
    let base = Path::new(experiment_file).parent().unwrap_or(Path::new(""));
    let path = base.join(&*file);
    let shown = path.display();
    let meta = std::fs::metadata(&path).map_err(|e| format!("{shown}: cannot read: {e}"))?;
    if !meta.is_file() || meta.len() > MAX_ACTUATOR_BYTES {
        return Err(format!(
            "{shown}: not a regular file of at most {MAX_ACTUATOR_BYTES} bytes"
        ));
    }
    let bytes = std::fs::read(&path).map_err(|e| format!("{shown}: cannot read: {e}"))?;
    let arr = crate::io::npy::parse(&bytes)
        .map_err(|e| format!("{shown}: {e}"))?
        .data;
    if arr.ncols() != 2 || arr.nrows() == 0 {
        return Err(format!(
            "{shown}: expected an N × 2 array of (x, y) in metres, got {} × {}",
            arr.nrows(),
            arr.ncols()
        ));
    }
    let positions: Vec<(f64, f64)> = arr.rows().into_iter().map(|r| (r[0], r[1])).collect();
    let check = ActuatorLayout::Positions {
        positions_m: Arc::new(positions.clone()),
        pitch_m: 1.0,
    };
    check
        .validate()
        .map_err(|e| format!("{shown}: {}", e.message))?;
    *layout = LayoutSpec::File {
        file: file.clone(),
        positions: Some(Arc::new(positions)),
        digest: format!("{:016x}", crate::random::fnv1a(&[&bytes])),
    };
    Ok(())
}

/// The median nearest-neighbour distance of a set of positions, m (a file layout's default
/// pitch).
pub fn median_nearest_neighbour_m(p: &[(f64, f64)]) -> f64 {
    let mut order: Vec<usize> = (0..p.len()).collect();
    order.sort_by(|&a, &b| p[a].0.total_cmp(&p[b].0));
    let mut nn: Vec<f64> = (0..order.len())
        .map(|i| {
            let a = p[order[i]];
            let mut best = f64::INFINITY;
            let mut look = |j: usize| {
                let b = p[order[j]];
                if (b.0 - a.0).abs() > best {
                    return false;
                }
                best = best.min((b.0 - a.0).hypot(b.1 - a.1));
                true
            };
            for j in i + 1..order.len() {
                if !look(j) {
                    break;
                }
            }
            for j in (0..i).rev() {
                if !look(j) {
                    break;
                }
            }
            best
        })
        .collect();
    nn.sort_by(f64::total_cmp);
    nn.get(nn.len() / 2).copied().unwrap_or(f64::NAN)
}

/// The lattice fields of a `[corrector] kind = "dm"`: only with a lattice layout, in range, a
/// projection defined there, at least one actuator near the pupil. `Err((field, why))`.
pub fn check_lattice(
    c: &super::PointConfig,
    lenslet_pitch_m: f64,
    pupil: &dyn Fn() -> ndarray::Array2<f64>,
) -> Result<(), (String, String)> {
    use crate::correct::dm::DmProjection;
    let super::CorrectorSpec::Dm {
        projection,
        layout,
        pitch_m,
        rotation_deg,
        margin_pitches,
        slave_seams,
        stitch_petals,
        valid,
        ..
    } = &c.corrector
    else {
        return Ok(());
    };
    let err = |f: &str, m: String| Err((format!("corrector.{f}"), m));
    if layout.is_fried() {
        for (name, set) in [
            ("pitch_m", pitch_m.is_some()),
            ("rotation_deg", *rotation_deg != 0.0),
            ("margin_pitches", margin_pitches.is_some()),
            ("slave_seams", *slave_seams),
            ("stitch_petals", *stitch_petals),
        ] {
            if set {
                return err(
                    name,
                    "only applies to a lattice layout (layout ≠ \"fried\")".into(),
                );
            }
        }
        return Ok(());
    }
    if (*slave_seams || *stitch_petals) && *layout != LayoutSpec::M4Like {
        let name = if *slave_seams {
            "slave_seams"
        } else {
            "stitch_petals"
        };
        return err(
            name,
            "only applies to layout = \"m4-like\" (the layout with petals)".into(),
        );
    }
    if *valid != super::DmValidRule::default() {
        return err(
            "valid",
            "is the Fried DM's rule; a lattice keeps actuators within margin_pitches of the pupil"
                .into(),
        );
    }
    if *projection == DmProjection::FourierLeastSquares {
        return err(
            "projection",
            "\"fourier-least-squares\" is defined on the Fried lattice only; use \"least-squares\", \
             \"deconvolution\", \"sampling\" or \"calibrated-mvm\""
                .into(),
        );
    }
    if !rotation_deg.is_finite() {
        return err(
            "rotation_deg",
            format!("must be finite, got {rotation_deg}"),
        );
    }
    let spec = lattice_spec(c, lenslet_pitch_m).expect("a lattice layout");
    crate::correct::dm::LatticeDm::select(&spec, &pupil(), c.telescope.diameter_m)
        .map(|_| ())
        .map_err(|e| (format!("corrector.{}", e.field), e.message))?;
    Ok(())
}

/// The lattice mirror's specification of a DM corrector (`None` for the Fried layout).
pub fn lattice_spec(
    c: &super::PointConfig,
    lenslet_pitch_m: f64,
) -> Option<crate::correct::dm::LatticeSpec> {
    let super::CorrectorSpec::Dm {
        coupling,
        layout,
        pitch_m,
        rotation_deg,
        margin_pitches,
        slave_seams,
        ..
    } = &c.corrector
    else {
        return None;
    };
    let pitch = pitch_m.unwrap_or_else(|| match layout {
        LayoutSpec::File {
            positions: Some(p), ..
        } => median_nearest_neighbour_m(p),
        _ => equal_density_pitch_m(lenslet_pitch_m),
    });
    Some(crate::correct::dm::LatticeSpec {
        layout: layout.lattice(pitch, *rotation_deg)?,
        coupling: *coupling,
        margin_pitches: margin_pitches.unwrap_or(1.0),
        slave_seams: *slave_seams,
    })
}

/// The triangular pitch of one actuator per lenslet area, `d·√(2/√3)` (reference §0).
pub fn equal_density_pitch_m(lenslet_pitch_m: f64) -> f64 {
    lenslet_pitch_m * (2.0 / 3f64.sqrt()).sqrt()
}
