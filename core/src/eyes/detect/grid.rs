//! The board's grid from corner candidates: grown from a seed by predicting each
//! neighbour from the steps already found (so the grid may bend with the lens' distortion),
//! then accepted only as the board's exact `inner_x × inner_y` rectangle.

use crate::eyes::ini::BoardSpec;
use nalgebra::Vector2;
use std::collections::{BTreeMap, VecDeque};

/// Why no board was reported. These describe the image, not a bug of the caller.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum GridError {
    /// Fewer X-junctions than the board has inner corners (no board, or not all of it).
    #[error("{found} corner candidates, fewer than the board's {need}")]
    TooFewCorners {
        /// Candidates found.
        found: usize,
        /// Inner corners of the board.
        need: usize,
    },
    /// No grid of exactly the board's size (a board partly out of view, or clutter).
    #[error("no {nx}x{ny} grid among {found} candidates (the largest grid had {largest})")]
    NoGrid {
        /// Candidates found.
        found: usize,
        /// The largest connected grid's corner count.
        largest: usize,
        /// The board's inner corners along x.
        nx: usize,
        /// The board's inner corners along y.
        ny: usize,
    },
}

type Cell = (i32, i32);

/// The grid grown from `seed`: cell → point index.
fn grow(points: &[Vector2<f64>], seed: usize) -> Option<BTreeMap<Cell, usize>> {
    let s = points[seed];
    let mut by_distance: Vec<usize> = (0..points.len()).filter(|&k| k != seed).collect();
    by_distance.sort_by(|&a, &b| (points[a] - s).norm().total_cmp(&(points[b] - s).norm()));
    let &n1 = by_distance.first()?;
    let u = points[n1] - s;
    let &n2 = by_distance.iter().find(|&&k| {
        let d = points[k] - s;
        d.norm() < 2.0 * u.norm() && (d.dot(&u) / (d.norm() * u.norm())).abs() < 0.5
    })?;
    let v = points[n2] - s;
    let mut grid: BTreeMap<Cell, usize> = BTreeMap::new();
    let mut used = vec![false; points.len()];
    for (cell, k) in [((0, 0), seed), ((1, 0), n1), ((0, 1), n2)] {
        grid.insert(cell, k);
        used[k] = true;
    }
    let mut queue: VecDeque<Cell> = grid.keys().copied().collect();
    while let Some(cell) = queue.pop_front() {
        for dir in [(1, 0), (-1, 0), (0, 1), (0, -1)] {
            let next = (cell.0 + dir.0, cell.1 + dir.1);
            if grid.contains_key(&next) {
                continue;
            }
            let step = step_along(points, &grid, cell, dir).unwrap_or(match dir {
                (1, 0) => u,
                (-1, 0) => -u,
                (0, 1) => v,
                _ => -v,
            });
            let predicted = points[grid[&cell]] + step;
            let tolerance = 0.35 * step.norm();
            let best = (0..points.len())
                .filter(|&k| !used[k])
                .map(|k| (k, (points[k] - predicted).norm()))
                .filter(|&(_, d)| d < tolerance)
                .min_by(|a, b| a.1.total_cmp(&b.1));
            if let Some((k, _)) = best {
                grid.insert(next, k);
                used[k] = true;
                queue.push_back(next);
            }
        }
    }
    Some(grid)
}

/// The image step from `cell` one cell along `dir`, from the nearest pair of known cells
/// along that direction (the cell's own back step first, then its neighbours' rows).
fn step_along(
    points: &[Vector2<f64>],
    grid: &BTreeMap<Cell, usize>,
    cell: Cell,
    dir: Cell,
) -> Option<Vector2<f64>> {
    let at = |c: Cell| grid.get(&c).map(|&k| points[k]);
    let back = (cell.0 - dir.0, cell.1 - dir.1);
    if let (Some(a), Some(b)) = (at(back), at(cell)) {
        // Second-order: continue the change of step when two steps back are known.
        let back2 = (cell.0 - 2 * dir.0, cell.1 - 2 * dir.1);
        return Some(match at(back2) {
            Some(c) => (b - a) + ((b - a) - (a - c)),
            None => b - a,
        });
    }
    let perp = (dir.1, dir.0);
    for k in [1, -1] {
        let side = (cell.0 + k * perp.0, cell.1 + k * perp.1);
        let ahead = (side.0 + dir.0, side.1 + dir.1);
        if let (Some(a), Some(b)) = (at(side), at(ahead)) {
            return Some(b - a);
        }
    }
    None
}

/// The board's corners in [`BoardSpec::points`] order, from candidate points.
pub(super) fn assemble(
    points: &[Vector2<f64>],
    spec: &BoardSpec,
    accept: &dyn Fn(&[Vector2<f64>]) -> bool,
) -> Result<Vec<Vector2<f64>>, GridError> {
    let need = spec.corners();
    if points.len() < need {
        return Err(GridError::TooFewCorners {
            found: points.len(),
            need,
        });
    }
    let mut largest = 0;
    for seed in 0..points.len().min(spec.corners()) {
        let Some(grid) = grow(points, seed) else {
            continue;
        };
        largest = largest.max(grid.len());
        if let Some(corners) = as_board(points, &grid, spec).filter(|c| accept(c)) {
            return Ok(corners);
        }
    }
    Err(GridError::NoGrid {
        found: points.len(),
        largest,
        nx: spec.inner_x,
        ny: spec.inner_y,
    })
}

/// The one full `inner_x × inner_y` (or transposed) rectangle of cells in the grid, if there
/// is exactly one: a grid that also caught an L-corner of the board's outline still holds
/// the board, while a board partly out of view holds none.
fn full_rectangle(grid: &BTreeMap<Cell, usize>, spec: &BoardSpec) -> Option<BTreeMap<Cell, usize>> {
    let mut shapes = vec![(spec.inner_x as i32, spec.inner_y as i32)];
    if spec.inner_x != spec.inner_y {
        shapes.push((spec.inner_y as i32, spec.inner_x as i32));
    }
    let mut found: Option<BTreeMap<Cell, usize>> = None;
    for &(ni, nj) in &shapes {
        for &(i0, j0) in grid.keys() {
            let full = (0..nj).all(|j| (0..ni).all(|i| grid.contains_key(&(i0 + i, j0 + j))));
            if full {
                if found.is_some() {
                    return None;
                }
                let sub = (0..nj)
                    .flat_map(|j| (0..ni).map(move |i| (i0 + i, j0 + j)))
                    .map(|c| (c, grid[&c]))
                    .collect();
                found = Some(sub);
            }
        }
    }
    found
}

/// The grid as the board, labelled, when it holds exactly one board-sized rectangle.
fn as_board(
    points: &[Vector2<f64>],
    grid: &BTreeMap<Cell, usize>,
    spec: &BoardSpec,
) -> Option<Vec<Vector2<f64>>> {
    let grid = &full_rectangle(grid, spec)?;
    let (i0, i1) = grid
        .keys()
        .fold((i32::MAX, i32::MIN), |(a, b), c| (a.min(c.0), b.max(c.0)));
    let (j0, j1) = grid
        .keys()
        .fold((i32::MAX, i32::MIN), |(a, b), c| (a.min(c.1), b.max(c.1)));
    let (ni, nj) = ((i1 - i0 + 1) as usize, (j1 - j0 + 1) as usize);
    let at = |i: usize, j: usize| points[grid[&(i0 + i as i32, j0 + j as i32)]];
    // Mean step along each grid axis.
    let mean_step = |di: usize, dj: usize| {
        let mut s = Vector2::zeros();
        for j in 0..nj - dj {
            for i in 0..ni - di {
                s += at(i + di, j + dj) - at(i, j);
            }
        }
        s
    };
    let (si, sj) = (mean_step(1, 0), mean_step(0, 1));
    // Which grid axis is the board's x.
    let transpose = if spec.inner_x != spec.inner_y {
        if (ni, nj) == (spec.inner_x, spec.inner_y) {
            false
        } else if (nj, ni) == (spec.inner_x, spec.inner_y) {
            true
        } else {
            return None;
        }
    } else {
        sj.x.abs() > si.x.abs()
    };
    let (ax, ay) = if transpose { (sj, si) } else { (si, sj) };
    let flip_x = ax.x < 0.0;
    let ax = if flip_x { -ax } else { ax };
    let ay_oriented = ax.x * ay.y - ax.y * ay.x > 0.0;
    let flip_y = !ay_oriented;
    let mut out = Vec::with_capacity(spec.corners());
    for by in 0..spec.inner_y {
        for bx in 0..spec.inner_x {
            let x = if flip_x { spec.inner_x - 1 - bx } else { bx };
            let y = if flip_y { spec.inner_y - 1 - by } else { by };
            let (i, j) = if transpose { (y, x) } else { (x, y) };
            out.push(at(i, j));
        }
    }
    Some(out)
}
