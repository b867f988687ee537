//! Tri-dexel workpiece: three orthogonal grids of dexel rays (along world x, y and z), each ray holding the
//! sorted material intervals along it (Van Hook 1986; Müller, Surmann & Weinert 2003, "tri-dexel").
//!
//! Grid g has its rays along axis g; they are indexed by the two other axes (t1, t2) in increasing axis order,
//! ray (i1, i2) passing through the cell centres t1 = min(t1) + (i1 + ½)·s(t1), t2 = min(t2) + (i2 + ½)·s(t2).
//! The spacing per axis is s(a) = extent(a) / n(a) with n(a) = round(extent(a) / spacing), so the box is tiled
//! exactly. Each ray represents the prism of cross-section s(t1)·s(t2) around it, so each grid alone gives a
//! volume Σ length·s(t1)·s(t2); the three are redundant views of the same solid (each exact along its own axis).
//!
//! The initial stock is the full box ([`TriDexel::new`]) or a closed triangle mesh ray cast into the grids of its
//! bounding box ([`TriDexel::from_mesh`], `mesh.rs`); [`TriDexel::reset`] restores whichever it was.

use std::sync::Arc;

use crate::error::CutterError;
use crate::stock::StockBox;

use super::intervals::IntervalList;

/// One grid of parallel dexel rays.
#[derive(Debug, Clone)]
pub struct DexelGrid {
    /// Axis of the rays (0 = x, 1 = y, 2 = z).
    pub axis: usize,
    /// The two transverse axes (increasing order).
    pub transverse: [usize; 2],
    /// Number of rays along each transverse axis.
    pub counts: [usize; 2],
    rays: Vec<IntervalList>,
}

impl DexelGrid {
    /// Index of ray (i1, i2).
    #[inline]
    pub fn index(&self, i1: usize, i2: usize) -> usize {
        i1 + self.counts[0] * i2
    }
    /// Ray (i1, i2).
    #[inline]
    pub fn ray(&self, i1: usize, i2: usize) -> &IntervalList {
        &self.rays[self.index(i1, i2)]
    }
    /// Ray (i1, i2), mutable.
    #[inline]
    pub fn ray_mut(&mut self, i1: usize, i2: usize) -> &mut IntervalList {
        let i = self.index(i1, i2);
        &mut self.rays[i]
    }
    /// All rays.
    pub fn rays(&self) -> &[IntervalList] {
        &self.rays
    }
}

/// The three grids over a box (the stock box, or the bounding box of a mesh stock: [`TriDexel::from_mesh`]).
#[derive(Debug, Clone)]
pub struct TriDexel {
    stock: StockBox,
    n: [usize; 3],
    s: [f64; 3],
    grids: [DexelGrid; 3],
    /// The initial rays of a stock that is not the full box (a mesh stock), restored by [`TriDexel::reset`].
    initial: Option<Arc<[Vec<IntervalList>; 3]>>,
}

/// Largest number of rays accepted (memory guard: ~32 bytes per ray).
pub const MAX_RAYS: usize = 50_000_000;

impl TriDexel {
    /// Full box of material at the requested nominal `spacing` (m).
    pub fn new(stock: StockBox, spacing: f64) -> Result<Self, CutterError> {
        stock.validate()?;
        if !(spacing.is_finite() && spacing > 0.0) {
            return Err(CutterError::InvalidParameter {
                name: "dexel.spacing".into(),
                value: spacing.to_string(),
                reason: "must be finite and > 0 (m)".into(),
            });
        }
        let e = stock.extent();
        let mut n = [0usize; 3];
        let mut s = [0.0; 3];
        for a in 0..3 {
            n[a] = ((e[a] / spacing).round() as usize).max(1);
            s[a] = e[a] / n[a] as f64;
        }
        let total = n[1] * n[2] + n[0] * n[2] + n[0] * n[1];
        if total > MAX_RAYS {
            return Err(CutterError::InvalidParameter {
                name: "dexel.spacing".into(),
                value: spacing.to_string(),
                reason: format!("{total} rays exceed the limit {MAX_RAYS}; use a coarser spacing or a smaller stock"),
            });
        }
        let grids = [0, 1, 2].map(|g| {
            let t = match g {
                0 => [1, 2],
                1 => [0, 2],
                _ => [0, 1],
            };
            let counts = [n[t[0]], n[t[1]]];
            DexelGrid {
                axis: g,
                transverse: t,
                counts,
                rays: vec![IntervalList::single(0.0, e[g] as f32); counts[0] * counts[1]],
            }
        });
        Ok(Self {
            stock,
            n,
            s,
            grids,
            initial: None,
        })
    }

    /// Replace the rays of the three grids (same counts as now) and make them the initial stock that
    /// [`TriDexel::reset`] restores (a mesh stock).
    pub(super) fn set_initial_rays(&mut self, rays: [Vec<IntervalList>; 3]) {
        for (g, r) in self.grids.iter_mut().zip(&rays) {
            assert_eq!(r.len(), g.rays.len(), "ray count of grid {}", g.axis);
            g.rays.clone_from(r);
        }
        self.initial = Some(Arc::new(rays));
    }

    /// Restore the initial stock: the full box, or the initial rays of a mesh stock.
    pub fn reset(&mut self) {
        if let Some(init) = &self.initial {
            for (g, r) in self.grids.iter_mut().zip(init.iter()) {
                g.rays.clone_from(r);
            }
            return;
        }
        let e = self.stock.extent();
        for g in &mut self.grids {
            let full = IntervalList::single(0.0, e[g.axis] as f32);
            g.rays.iter_mut().for_each(|r| *r = full.clone());
        }
    }

    /// Whether the initial stock is the full box (not a mesh stock).
    pub fn is_box_stock(&self) -> bool {
        self.initial.is_none()
    }

    /// The stock box.
    pub fn stock(&self) -> &StockBox {
        &self.stock
    }
    /// Cells per axis.
    pub fn counts(&self) -> [usize; 3] {
        self.n
    }
    /// Actual spacing per axis (m).
    pub fn spacing(&self) -> [f64; 3] {
        self.s
    }
    /// Grid whose rays run along axis `g`.
    pub fn grid(&self, g: usize) -> &DexelGrid {
        &self.grids[g]
    }
    /// Mutable grid.
    pub fn grid_mut(&mut self, g: usize) -> &mut DexelGrid {
        &mut self.grids[g]
    }
    /// World coordinate of the centre of cell `i` along axis `a`.
    #[inline]
    pub fn cell_centre(&self, a: usize, i: usize) -> f64 {
        self.stock.min[a] + (i as f64 + 0.5) * self.s[a]
    }
    /// Cross-section area represented by one ray of grid `g` (m²).
    #[inline]
    pub fn ray_area(&self, g: usize) -> f64 {
        let t = self.grids[g].transverse;
        self.s[t[0]] * self.s[t[1]]
    }
    /// Material volume seen by grid `g` (m³).
    pub fn volume(&self, g: usize) -> f64 {
        self.grids[g]
            .rays
            .iter()
            .map(IntervalList::length)
            .sum::<f64>()
            * self.ray_area(g)
    }
    /// Total number of rays.
    pub fn n_rays(&self) -> usize {
        self.grids.iter().map(|g| g.rays.len()).sum()
    }
    /// Memory used by the rays (bytes, inline storage plus spilled intervals).
    pub fn memory_bytes(&self) -> usize {
        self.grids
            .iter()
            .flat_map(|g| g.rays.iter())
            .map(|r| {
                std::mem::size_of::<IntervalList>()
                    + match r {
                        IntervalList::Heap(v) => v.capacity() * 8,
                        IntervalList::Inline { .. } => 0,
                    }
            })
            .sum()
    }
}
