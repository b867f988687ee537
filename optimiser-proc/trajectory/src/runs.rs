//! The passes of a whole-program path ([`Path::feed_runs`]) and the block at an abscissa: which parts are
//! machining passes (runs of feed moves) and which are rapids between them (see the [`crate::path`] module doc,
//! "Rapids (G0) and stops").

use serde::{Deserialize, Serialize};

use crate::path::{BlockSpan, Path};

/// A machining pass of the path: a maximal run of consecutive feed blocks ([`Path::feed_runs`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FeedRun {
    /// Abscissa of the run start (m).
    pub s_start: f64,
    /// Abscissa of the run end (m).
    pub s_end: f64,
    /// Index of its first block in [`Path::block_spans`].
    pub first_block: usize,
    /// Index of its last block in [`Path::block_spans`].
    pub last_block: usize,
}

impl Path {
    /// The machining passes: s-ranges `(s_start, s_end)` (m) of the maximal runs of consecutive feed blocks,
    /// with the index range of their blocks in [`Path::block_spans`], in order.
    pub fn feed_runs(&self) -> Vec<FeedRun> {
        let mut out: Vec<FeedRun> = Vec::new();
        for (k, b) in self.block_spans().iter().enumerate() {
            if b.rapid {
                continue;
            }
            match out.last_mut() {
                Some(r) if r.last_block + 1 == k => {
                    r.last_block = k;
                    r.s_end = b.s_end;
                }
                _ => out.push(FeedRun {
                    s_start: b.s_start,
                    s_end: b.s_end,
                    first_block: k,
                    last_block: k,
                }),
            }
        }
        out
    }

    /// The block at abscissa s (the first whose range holds s; clamped to the first and last blocks).
    pub fn span_at(&self, s: f64) -> &BlockSpan {
        let k = self.block_spans().partition_point(|b| b.s_end < s);
        &self.block_spans()[k.min(self.block_spans().len() - 1)]
    }

    /// Whether abscissa s lies on a rapid block (block ends belong to the feed side).
    pub fn is_rapid_at(&self, s: f64) -> bool {
        self.block_spans()
            .iter()
            .any(|b| b.rapid && s > b.s_start && s < b.s_end)
    }
}
