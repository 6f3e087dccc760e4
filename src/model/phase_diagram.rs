//! The model phase diagram in the (phi, sigma) plane, the paper's Fig. 5.
//!
//! "red" boundary: the jammed region (unstable or no flow) of eq. (1); below phi_sigma it is the
//! unstable interval, above it the upper edge becomes the yield stress (the kink), and above
//! phi_eta its lower edge is sigma = 0. "blue" boundary: the metastable region around it, where a
//! stable state's rate is also reached on the other stable branch. For b = 0 there is no
//! metastable region and the red curve is the yield stress (-a/c)^(2/3) above phi_eta.

use super::ModelParams;
use serde::Serialize;

/// The phase boundaries at one packing fraction; `None` where the region is absent.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PhaseDiagramRow {
    pub phi: f64,
    /// lower edge of the jammed region ("red")
    pub jammed_lower: Option<f64>,
    /// upper edge of the jammed region ("red"); the yield stress above phi_sigma
    pub jammed_upper: Option<f64>,
    /// lower edge of the metastable region ("blue"); equals `jammed_lower` where no lower branch
    pub metastable_lower: Option<f64>,
    /// upper edge of the metastable region ("blue"); equals `jammed_upper` where no lower branch
    pub metastable_upper: Option<f64>,
}

/// The phase boundaries of `params` at each phi of `phis`.
pub fn phase_diagram(params: &ModelParams, phis: &[f64]) -> Vec<PhaseDiagramRow> {
    phis.iter()
        .map(|&phi| {
            let curve = params.at(phi).flow_curve();
            let (jammed_lower, jammed_upper) = match curve.jammed {
                Some((lo, hi)) => (Some(lo), Some(hi)),
                None => (None, None),
            };
            PhaseDiagramRow {
                phi,
                jammed_lower,
                jammed_upper,
                metastable_lower: curve.metastable_lower.map(|m| m.0).or(jammed_lower),
                metastable_upper: curve.metastable_upper.map(|m| m.1).or(jammed_upper),
            }
        })
        .collect()
}
