//! The relative difference e_rel between runs (eq. 4.5) of the fields in their field files.
//!
//! For runs r_1 … r_n of one field f (e.g. D_xx for several μ, d or v_c),
//! f̄ = Σ_i f(·, r_i) / n (4.6) and
//! e_rel(f; r_i) = { ∫ (f̄ − f(·, r_i))² / ∫ f̄² }^½ (4.5),
//! the integrals taken over the nodes where the field is valid in every run (the grid is
//! uniform, so the cell area cancels). The paper integrates along a line of constant y; that
//! is [`compare`] with `row = Some(Y)`, and `None` integrates over the whole grid. For two
//! runs e_rel is the same for both: |f_1 − f_2|₂ / |f_1 + f_2|₂. e_rel is undefined (`None`)
//! where no node is shared or f̄ vanishes at every shared node.

use super::{FieldSet, OutputError, profile::row_at};
use crate::grid::Grid;
use std::path::PathBuf;

/// e_rel of one field for each run.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    pub field: String,
    /// Number of nodes valid in every run.
    pub nodes: usize,
    /// e_rel(f; r_i), in the order of the runs.
    pub e_rel: Vec<Option<f64>>,
}

/// The grids of two field files differ.
#[derive(Debug, thiserror::Error)]
#[error(
    "the grids differ: {a} has {}; {b} has {}",
    describe(grid_a),
    describe(grid_b)
)]
pub struct GridsDiffer {
    pub a: PathBuf,
    pub grid_a: Grid,
    pub b: PathBuf,
    pub grid_b: Grid,
}

/// Errors of a comparison.
#[derive(Debug, thiserror::Error)]
pub enum CompareError {
    #[error(transparent)]
    Grids(Box<GridsDiffer>),
    #[error("{path}: {source}")]
    Field { path: PathBuf, source: OutputError },
    #[error("comparing needs at least two runs, got {0}")]
    TooFew(usize),
}

/// A grid in words, for messages.
fn describe(g: &Grid) -> String {
    format!(
        "h = {}, X from {} to {} (nx = {}), Y from {} to {} (ny = {})",
        g.h,
        g.x(0),
        g.x(g.nx.saturating_sub(1)),
        g.nx,
        g.y(0),
        g.y(g.ny.saturating_sub(1)),
        g.ny
    )
}

/// e_rel (4.5) of each run from the values of a field at the shared nodes, one slice per run
/// (all of one length).
pub fn e_rel(runs: &[&[f64]]) -> Vec<Option<f64>> {
    let n = runs.len() as f64;
    let nodes = runs.first().map_or(0, |r| r.len());
    let mean: Vec<f64> = (0..nodes)
        .map(|k| runs.iter().map(|r| r[k]).sum::<f64>() / n)
        .collect();
    let norm: f64 = mean.iter().map(|m| m * m).sum();
    runs.iter()
        .map(|r| {
            let diff: f64 = r.iter().zip(&mean).map(|(v, m)| (m - v) * (m - v)).sum();
            (norm > 0.0).then(|| (diff / norm).sqrt())
        })
        .collect()
}

/// e_rel of each of `fields` between the runs `sets` (each with the path it came from), over
/// the whole grid or, with `row = Some(Y)`, along the row at Y.
pub fn compare(
    sets: &[(PathBuf, FieldSet)],
    fields: &[String],
    row: Option<f64>,
) -> Result<Vec<Comparison>, CompareError> {
    let [(path_a, first), rest @ ..] = sets else {
        return Err(CompareError::TooFew(sets.len()));
    };
    if rest.is_empty() {
        return Err(CompareError::TooFew(1));
    }
    for (path, set) in rest {
        if set.grid != first.grid {
            return Err(CompareError::Grids(Box::new(GridsDiffer {
                a: path_a.clone(),
                grid_a: first.grid,
                b: path.clone(),
                grid_b: set.grid,
            })));
        }
    }
    let nodes: Vec<usize> = match row {
        Some(y) => {
            let iy = row_at(first, y).map_err(|source| CompareError::Field {
                path: path_a.clone(),
                source,
            })?;
            (0..first.grid.nx)
                .map(|ix| first.grid.index(ix, iy))
                .collect()
        }
        None => (0..first.grid.len()).collect(),
    };
    fields
        .iter()
        .map(|name| compare_field(sets, name, &nodes))
        .collect()
}

/// e_rel of field `name` over those of `nodes` where it is valid in every run.
fn compare_field(
    sets: &[(PathBuf, FieldSet)],
    name: &str,
    nodes: &[usize],
) -> Result<Comparison, CompareError> {
    let values = sets
        .iter()
        .map(|(path, set)| {
            let field = set.field(name).map_err(|source| CompareError::Field {
                path: path.clone(),
                source,
            })?;
            Ok(set.written_values(field))
        })
        .collect::<Result<Vec<_>, CompareError>>()?;
    let shared: Vec<usize> = nodes
        .iter()
        .copied()
        .filter(|&k| values.iter().all(|v| v[k].is_finite()))
        .collect();
    let runs: Vec<Vec<f64>> = values
        .iter()
        .map(|v| shared.iter().map(|&k| v[k]).collect())
        .collect();
    let slices: Vec<&[f64]> = runs.iter().map(Vec::as_slice).collect();
    let e = if shared.is_empty() {
        vec![None; sets.len()]
    } else {
        e_rel(&slices)
    };
    Ok(Comparison {
        field: name.to_string(),
        nodes: shared.len(),
        e_rel: e,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_runs_share_one_e_rel() {
        let a = [1.0, 2.0, 3.0];
        let b = [1.5, 1.0, 3.0];
        let e = e_rel(&[&a, &b]);
        // |a − b| / |a + b| = sqrt(0.25 + 1) / sqrt(6.25 + 9 + 36).
        let want = (1.25f64 / 51.25).sqrt();
        for x in e {
            assert!((x.unwrap() - want).abs() < 1e-15);
        }
    }

    #[test]
    fn three_runs_follow_the_mean() {
        let (a, b, c) = ([1.0, 0.0], [2.0, 0.0], [3.0, 3.0]);
        let e = e_rel(&[&a, &b, &c]);
        // f̄ = (2, 1); |f̄|² = 5.
        let want = [(1.0f64 + 1.0) / 5.0, 1.0 / 5.0, (1.0 + 4.0) / 5.0].map(f64::sqrt);
        for (x, w) in e.into_iter().zip(want) {
            assert!((x.unwrap() - w).abs() < 1e-15);
        }
    }

    #[test]
    fn a_vanishing_mean_has_no_e_rel() {
        assert_eq!(e_rel(&[&[1.0, -2.0], &[-1.0, 2.0]]), vec![None, None]);
    }
}
