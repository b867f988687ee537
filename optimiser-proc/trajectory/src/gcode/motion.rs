//! The motion of a block (ISO 6983-1, RS274/NGC §3.5.2–3.5.3): G0 rapids, G1 lines, G2/G3 arcs and helices in
//! the XY plane (centre by I/J, always incremental, or by R), in the program frame and SI units; and the
//! machine-reference moves G28/G30 (return to a reference point) and G53 (machine coordinates), whose targets lie
//! outside the program frame: each is simulated as a rapid retract in the air, straight up at the current X/Y to
//! max(current Z, safe Z) (see [`super::ParseOptions::safe_z`]), with a warning naming the line.

use std::f64::consts::PI;

use nalgebra::{Vector2, Vector3};

use super::block::Parts;
use super::program::{MotionBlock, MotionKind};
use super::state::{Interpreter, Mode};
use super::words::Word;

impl Interpreter<'_> {
    /// Appends a block from the current position to `end` under the current modal state.
    fn push(&mut self, line: usize, kind: MotionKind, end: Vector3<f64>, feed: Option<f64>) {
        self.blocks.push(MotionBlock {
            line,
            kind,
            start: self.position,
            end,
            feed,
            spindle_speed: self.spindle_speed,
            spindle: self.spindle,
            tool: self.tool,
            length_offset: self.length_offset,
        });
        self.position = end;
    }

    /// G28 / G30 / G53: a rapid retract at the current X/Y (a feed motion word with it is refused).
    pub(super) fn retract(&mut self, word: &Word, p: &Parts, line: usize, failed: bool) {
        self.retracts = true;
        if let Some((Mode::Linear | Mode::Cw | Mode::Ccw, text)) = p.motion {
            self.err(
                line,
                format!(
                    "'{}' with '{text}': a machine-reference move is simulated as a rapid, give it with G0 \
                     or alone",
                    word.text
                ),
            );
            return;
        }
        if p.ij.iter().any(Option::is_some) || p.radius.is_some() {
            self.err(line, "I/J/R words outside a G2/G3 arc".into());
            return;
        }
        if failed {
            return;
        }
        let z = self
            .safe_z
            .map_or(self.position.z, |s| s.max(self.position.z));
        let what = if word.text.starts_with("G53") {
            "move in machine coordinates"
        } else {
            "return to a machine reference point"
        };
        let xy = if p.axes[0].is_some() || p.axes[1].is_some() {
            "; its X/Y are not simulated"
        } else {
            ""
        };
        self.warn(
            line,
            format!(
                "'{}' ({what}) simulated as a rapid retract in the air to the safe height Z{:.3} {} at the \
                 current X/Y{xy}",
                word.text,
                z / self.unit,
                self.unit_name()
            ),
        );
        let target = Vector3::new(self.position.x, self.position.y, z);
        if (target - self.position).norm() >= 1e-12 {
            self.push(line, MotionKind::Rapid, target, None);
        }
    }

    /// The block's move in the active motion mode, if it has coordinates. A block that already failed (`failed`)
    /// only moves the position.
    pub(super) fn motion(&mut self, p: &Parts, line: usize, failed: bool) {
        let has_axes = p.axes.iter().any(Option::is_some);
        let has_arc_words = p.ij.iter().any(Option::is_some) || p.radius.is_some();
        if !has_axes && !has_arc_words {
            return;
        }
        let Some(mode) = self.mode else {
            if !failed && !self.mode_reported {
                self.mode_reported = true;
                self.err(
                    line,
                    "coordinates without an active motion mode (G0/G1/G2/G3)".into(),
                );
            }
            return;
        };
        if mode == Mode::Cycle {
            // The coordinates of a refused canned cycle (already reported).
            return;
        }
        if has_arc_words && !matches!(mode, Mode::Cw | Mode::Ccw) {
            if !failed {
                self.err(line, "I/J/R words outside a G2/G3 arc".into());
            }
            return;
        }
        let mut target = self.position;
        for (k, a) in p.axes.iter().enumerate() {
            if let Some(v) = a {
                if self.absolute {
                    target[k] = v * self.unit;
                } else {
                    target[k] += v * self.unit;
                }
            }
        }
        if failed {
            self.position = target;
            return;
        }
        let feed = if mode == Mode::Rapid {
            None
        } else {
            match self.feed {
                Some(f) => Some(f),
                None => {
                    if !self.feed_reported {
                        self.feed_reported = true;
                        self.err(
                            line,
                            "feed move without a feed rate: no F word before the first G1/G2/G3"
                                .into(),
                        );
                    }
                    self.position = target;
                    return;
                }
            }
        };
        let start = self.position;
        let kind = match mode {
            Mode::Rapid | Mode::Linear | Mode::Cycle => {
                if (target - start).norm() < 1e-12 {
                    self.warn(line, "zero-length move ignored".into());
                    return;
                }
                if mode == Mode::Rapid {
                    MotionKind::Rapid
                } else {
                    MotionKind::Linear
                }
            }
            Mode::Cw | Mode::Ccw => match self.arc(mode, start, target, p.ij, p.radius) {
                Ok(kind) => kind,
                Err(message) => {
                    self.err(line, message);
                    self.position = target;
                    return;
                }
            },
        };
        self.push(line, kind, target, feed);
    }

    /// The arc of a G2/G3 block from `start` to `end`; the error is the message.
    fn arc(
        &self,
        mode: Mode,
        start: Vector3<f64>,
        end: Vector3<f64>,
        ij: [Option<f64>; 2],
        radius: Option<f64>,
    ) -> Result<MotionKind, String> {
        let s2 = start.xy();
        let e2 = end.xy();
        let ccw = mode == Mode::Ccw;
        let tol = self.options.arc_radius_tolerance;
        let chord = (e2 - s2).norm();
        let center = match (ij, radius) {
            ([None, None], None) => {
                return Err("arc without centre: give I/J or R".into());
            }
            ([Some(_), _] | [_, Some(_)], Some(_)) => {
                return Err("arc with both I/J and R".into());
            }
            ([i, j], None) => s2 + Vector2::new(i.unwrap_or(0.0), j.unwrap_or(0.0)) * self.unit,
            ([None, None], Some(r_prog)) => {
                let r = r_prog * self.unit;
                if chord < 1e-12 {
                    return Err(format!("R-format arc with coincident start and end (R{r_prog}): a full circle needs I/J"));
                }
                let half = 0.5 * chord;
                let h2 = r * r - half * half;
                if h2 < -(tol * (2.0 * r.abs() + tol)) {
                    return Err(format!(
                        "arc radius R{r_prog} too small for the chord of {:.6} (program units)",
                        chord / self.unit
                    ));
                }
                let h = h2.max(0.0).sqrt();
                let c = (e2 - s2) / chord;
                let left = Vector2::new(-c.y, c.x);
                // Minor arc (R > 0): centre on the left for CCW, on the right for CW; R < 0 flips it.
                let side = if ccw == (r > 0.0) { 1.0 } else { -1.0 };
                0.5 * (s2 + e2) + left * (side * h)
            }
        };
        let r0 = (s2 - center).norm();
        let r1 = (e2 - center).norm();
        if r0 < 1e-9 {
            return Err("arc with zero radius (centre on the start point)".into());
        }
        if (r1 - r0).abs() > tol {
            return Err(format!(
                    "arc radius mismatch: start radius {:.6}, end radius {:.6} (program units), difference {:.6} > tolerance {:.6}",
                    r0 / self.unit,
                    r1 / self.unit,
                    (r1 - r0).abs() / self.unit,
                    tol / self.unit
                ));
        }
        let a0 = (s2.y - center.y).atan2(s2.x - center.x);
        let a1 = (e2.y - center.y).atan2(e2.x - center.x);
        let sweep = if chord < 1e-12 {
            if ccw {
                2.0 * PI
            } else {
                -2.0 * PI
            }
        } else if ccw {
            let d = (a1 - a0).rem_euclid(2.0 * PI);
            if d == 0.0 {
                2.0 * PI
            } else {
                d
            }
        } else {
            let d = (a0 - a1).rem_euclid(2.0 * PI);
            -(if d == 0.0 { 2.0 * PI } else { d })
        };
        Ok(MotionKind::Arc {
            center,
            radius_start: r0,
            radius_end: r1,
            angle_start: a0,
            sweep,
        })
    }
}
