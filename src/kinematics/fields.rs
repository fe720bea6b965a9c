//! Strain rate, spin and acceleration on the grid (eqs. 4.2–4.4; DESIGN §4.4).

use crate::grid::Grid;

/// Velocity gradient, strain rate and acceleration at the grid nodes of one window.
///
/// Units: 1/time for L, D, |D|, spin; length/time² for a. Invalid nodes (masked, or without a
/// neighbour along an axis) hold NaN in every field and `valid == false`.
#[derive(Debug, Clone, PartialEq)]
pub struct Kinematics {
    pub grid: Grid,
    /// Time of the window's centre.
    pub t: f64,
    /// Nodes where every field below is defined.
    pub valid: Vec<bool>,
    /// The (smoothed) velocity V in the plough frame.
    pub vx: Vec<f64>,
    pub vy: Vec<f64>,
    /// L_ij = ∂V_i/∂X_j.
    pub lxx: Vec<f64>,
    pub lxy: Vec<f64>,
    pub lyx: Vec<f64>,
    pub lyy: Vec<f64>,
    /// D = (L + Lᵀ)/2.
    pub dxx: Vec<f64>,
    pub dxy: Vec<f64>,
    pub dyy: Vec<f64>,
    /// |D| = (D_ij D_ij)^½.
    pub dnorm: Vec<f64>,
    /// tr D (dilatation rate).
    pub dilatation: Vec<f64>,
    /// Spin W_xy = (L_xy − L_yx)/2.
    pub spin: Vec<f64>,
    /// D in the plough's axes n̂ = (sin α, cos α), t̂ = (−cos α, sin α) (Fig. 9).
    pub dnn: Vec<f64>,
    pub dtt: Vec<f64>,
    pub dnt: Vec<f64>,
    /// a = ∂V/∂t + L·V.
    pub ax: Vec<f64>,
    pub ay: Vec<f64>,
}
