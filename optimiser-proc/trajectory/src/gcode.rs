//! CAM input: parser for the ISO 6983 / RS274 subset that CAM post-processors emit for 3-axis milling
//! (G0/G1/G2/G3, G17, G20/G21, G90/G91, F, S, N, comments). This is the "CAM software" box of the paper's
//! Fig. 1 (section 2.2: "Initially generated from CAM software, the trajectory is considered as a path with a
//! speed profile"). Reference for the word semantics: ISO 6983-1:2009 and the NIST RS274/NGC interpreter
//! report (Kramer, Proctor, Messina 2000), §3.5 (modal groups) and §3.5.3 (arcs, centre and radius format).
//!
//! Conventions:
//! - Output coordinates are in the PROGRAM frame, SI units: metres; feeds in m/s (F is units per minute,
//!   G94); spindle speed in rad/s (S is rpm).
//! - Default modal state: G17, G21 (mm), G90 (absolute), no motion mode, no feed. The position before the first
//!   move is [`ParseOptions::start_position`].
//! - Arcs (G2 clockwise, G3 counter-clockwise, seen from +Z looking down on the XY plane): centre given by
//!   I, J (always incremental from the start point) or by R (R > 0: arc ≤ 180°, R < 0: arc > 180°). A Z change
//!   makes a helix. With I, J the start and end radii must agree within
//!   [`ParseOptions::arc_radius_tolerance`]; a small admissible mismatch is absorbed by a radius varying
//!   linearly with the angle (as the RS274/NGC interpreter does), so the end point is reached exactly.
//! - Harmless words give a [`Warning`] and are ignored: M words (spindle, coolant, program stop/end), T tool
//!   words, O program numbers, G40/G49/G80/G94 (cancel codes that restate the defaults), G54–G59 (work
//!   offsets: the program frame is placed by the job's `world_from_program`), G61/G64 (path control), G98/G99. After M2/M30 the rest of the
//!   file is ignored (warning).
//! - Everything that would change the geometry or timing in a way this crate does not model is an error with
//!   file, line and the offending word: other planes (G18/G19), cutter or tool-length compensation (G41/G42/G43),
//!   machine-coordinate moves (G28/G53), dwell (G4), canned cycles, inverse-time or per-revolution feed
//!   (G93/G95), rotary axes (A/B/C: the tool orientation is fixed by the job), parameters/expressions.

use std::f64::consts::PI;
use std::path::Path as FsPath;

use nalgebra::{Vector2, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::{Result, TrajectoryError};

/// Options of the G-code parser.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ParseOptions {
    /// Position of the tool before the first move, program frame (m). Default [0, 0, 0]. Only the moves before
    /// the first absolute coordinate depend on it (usually the approach rapid, which is not machined).
    pub start_position: [f64; 3],
    /// Admissible difference between start and end radius of an I/J arc (m). Default 5e-6 m (0.005 mm,
    /// covering the rounding of CAM output printed with 3 decimals in mm).
    pub arc_radius_tolerance: f64,
}

impl Default for ParseOptions {
    fn default() -> Self {
        Self {
            start_position: [0.0; 3],
            arc_radius_tolerance: 5e-6,
        }
    }
}

/// Geometry of one motion block.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum MotionKind {
    /// G0 rapid positioning (straight line at machine speed, not machining).
    Rapid,
    /// G1 straight feed move.
    Linear,
    /// G2/G3 circular (or helical) feed move in the XY plane.
    Arc {
        /// Arc centre in the XY plane of the program frame (m).
        center: Vector2<f64>,
        /// Radius at the start point (m).
        radius_start: f64,
        /// Radius at the end point (m); equal to `radius_start` within the parser tolerance.
        radius_end: f64,
        /// Polar angle of the start point about the centre (rad).
        angle_start: f64,
        /// Signed swept angle about +Z (rad): negative for G2 (clockwise), positive for G3; |sweep| ≤ 2π.
        sweep: f64,
    },
}

/// One motion block of the program, in the program frame and SI units.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MotionBlock {
    /// 1-based source line of the block.
    pub line: usize,
    /// Line, arc or rapid.
    pub kind: MotionKind,
    /// Tool tip position at the start of the block, program frame (m).
    pub start: Vector3<f64>,
    /// Tool tip position at the end of the block, program frame (m).
    pub end: Vector3<f64>,
    /// Programmed feed (m/s); `None` for rapids.
    pub feed: Option<f64>,
    /// Programmed spindle speed (rad/s), if an S word was given before.
    pub spindle_speed: Option<f64>,
}

impl MotionBlock {
    /// True for G1/G2/G3 blocks (machining moves).
    pub fn is_feed(&self) -> bool {
        !matches!(self.kind, MotionKind::Rapid)
    }

    /// Point at the block parameter `w` ∈ [0, 1] (program frame, m). For arcs `w` is the angle fraction.
    pub fn point_at(&self, w: f64) -> Vector3<f64> {
        match self.kind {
            MotionKind::Rapid | MotionKind::Linear => self.start + (self.end - self.start) * w,
            MotionKind::Arc {
                center,
                radius_start,
                radius_end,
                angle_start,
                sweep,
            } => {
                let phi = angle_start + w * sweep;
                let r = radius_start + w * (radius_end - radius_start);
                let z = self.start.z + w * (self.end.z - self.start.z);
                Vector3::new(center.x + r * phi.cos(), center.y + r * phi.sin(), z)
            }
        }
    }

    /// Derivative d(point)/dw at the block parameter `w` (m).
    pub fn derivative_at(&self, w: f64) -> Vector3<f64> {
        match self.kind {
            MotionKind::Rapid | MotionKind::Linear => self.end - self.start,
            MotionKind::Arc {
                radius_start,
                radius_end,
                angle_start,
                sweep,
                ..
            } => {
                let phi = angle_start + w * sweep;
                let r = radius_start + w * (radius_end - radius_start);
                let dr = radius_end - radius_start;
                let (s, c) = phi.sin_cos();
                Vector3::new(
                    dr * c - r * sweep * s,
                    dr * s + r * sweep * c,
                    self.end.z - self.start.z,
                )
            }
        }
    }

    /// Length of the block (m): exact for lines and circular arcs/helices, mean radius for the (tiny) spiral
    /// absorbing an admissible radius mismatch.
    pub fn length(&self) -> f64 {
        match self.kind {
            MotionKind::Rapid | MotionKind::Linear => (self.end - self.start).norm(),
            MotionKind::Arc {
                radius_start,
                radius_end,
                sweep,
                ..
            } => {
                let r = 0.5 * (radius_start + radius_end);
                let dz = self.end.z - self.start.z;
                ((r * sweep).powi(2) + dz * dz).sqrt()
            }
        }
    }
}

/// A non-fatal remark of the parser (ignored harmless word).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Warning {
    /// 1-based source line.
    pub line: usize,
    /// What was ignored and why.
    pub message: String,
}

/// A parsed program: motion blocks in source order (rapids included) and the warnings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Program {
    /// File name or label, for messages.
    pub file: String,
    /// Motion blocks in source order.
    pub blocks: Vec<MotionBlock>,
    /// Ignored harmless words.
    pub warnings: Vec<Warning>,
}

impl Program {
    /// Feed blocks only (G1/G2/G3), in order.
    pub fn feed_blocks(&self) -> impl Iterator<Item = &MotionBlock> {
        self.blocks.iter().filter(|b| b.is_feed())
    }

    /// Splits the program into machining passes: maximal runs of consecutive feed blocks, separated by rapids.
    /// Each pass is a continuous tool path that [`crate::Path::from_blocks`] accepts.
    pub fn passes(&self) -> Vec<&[MotionBlock]> {
        self.blocks
            .split(|b| !b.is_feed())
            .filter(|p| !p.is_empty())
            .collect()
    }
}

/// Reads and parses a G-code file.
pub fn parse_file(path: &FsPath, options: &ParseOptions) -> Result<Program> {
    let text = std::fs::read_to_string(path).map_err(|source| TrajectoryError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse_str(&text, &path.display().to_string(), options)
}

/// One word of a block: letter, value and the source text (for messages).
#[derive(Debug, Clone)]
struct Word {
    letter: char,
    value: f64,
    text: String,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mode {
    Rapid,
    Linear,
    Cw,
    Ccw,
}

struct Parser<'a> {
    file: &'a str,
    options: &'a ParseOptions,
    position: Vector3<f64>,
    /// Metres per program unit.
    unit: f64,
    absolute: bool,
    mode: Option<Mode>,
    feed: Option<f64>,
    spindle: Option<f64>,
    blocks: Vec<MotionBlock>,
    warnings: Vec<Warning>,
}

/// Parses G-code text. `file` labels the messages (`file:line: message`).
pub fn parse_str(text: &str, file: &str, options: &ParseOptions) -> Result<Program> {
    if !(options.arc_radius_tolerance.is_finite() && options.arc_radius_tolerance >= 0.0) {
        return Err(TrajectoryError::InvalidParameter {
            name: "arc_radius_tolerance",
            message: format!(
                "must be finite and >= 0, got {}",
                options.arc_radius_tolerance
            ),
        });
    }
    let mut p = Parser {
        file,
        options,
        position: Vector3::from(options.start_position),
        unit: 1e-3,
        absolute: true,
        mode: None,
        feed: None,
        spindle: None,
        blocks: Vec::new(),
        warnings: Vec::new(),
    };
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let words = p.tokenize(raw, line)?;
        if words.is_empty() {
            continue;
        }
        if p.block(&words, line)? {
            // M2 / M30: end of program.
            if text.lines().skip(line).any(|l| !l.trim().is_empty()) {
                p.warn(
                    line,
                    "program end (M2/M30): the remaining lines are ignored".into(),
                );
            }
            break;
        }
    }
    Ok(Program {
        file: file.to_string(),
        blocks: p.blocks,
        warnings: p.warnings,
    })
}

impl Parser<'_> {
    fn err(&self, line: usize, message: String) -> TrajectoryError {
        TrajectoryError::Parse {
            file: self.file.to_string(),
            line,
            message,
        }
    }

    fn warn(&mut self, line: usize, message: String) {
        self.warnings.push(Warning { line, message });
    }

    /// Splits a line into words, removing `( … )` and `;` comments.
    fn tokenize(&self, raw: &str, line: usize) -> Result<Vec<Word>> {
        let mut words = Vec::new();
        let chars: Vec<char> = raw.chars().collect();
        let trimmed = raw.trim();
        if trimmed == "%" {
            return Ok(words);
        }
        let mut i = 0;
        while i < chars.len() {
            let c = chars[i];
            if c.is_whitespace() {
                i += 1;
            } else if c == ';' {
                break;
            } else if c == '(' {
                match chars[i + 1..].iter().position(|&d| d == ')') {
                    Some(k) => {
                        if chars[i + 1..i + 1 + k].contains(&'(') {
                            return Err(self.err(line, "nested comment '(' inside '( … )'".into()));
                        }
                        i += k + 2;
                    }
                    None => return Err(self.err(line, "unclosed comment '('".into())),
                }
            } else if c.is_ascii_alphabetic() {
                let letter = c.to_ascii_uppercase();
                let mut j = i + 1;
                while j < chars.len() && (chars[j] == ' ' || chars[j] == '\t') {
                    j += 1;
                }
                let start = j;
                while j < chars.len()
                    && (chars[j].is_ascii_digit() || matches!(chars[j], '.' | '+' | '-'))
                {
                    j += 1;
                }
                let number: String = chars[start..j].iter().collect();
                let text: String = std::iter::once(letter).chain(number.chars()).collect();
                if number.is_empty() {
                    let next: String = chars[start..].iter().take(8).collect();
                    return Err(self.err(
                        line,
                        format!("word '{letter}' has no number (followed by \"{next}\")"),
                    ));
                }
                let value: f64 = number
                    .parse()
                    .ok()
                    .filter(|v: &f64| v.is_finite())
                    .ok_or_else(|| self.err(line, format!("malformed number in word '{text}'")))?;
                words.push(Word {
                    letter,
                    value,
                    text,
                });
                i = j;
            } else if c == '%' && words.is_empty() && i == 0 {
                i += 1;
            } else {
                let what = match c {
                    '#' | '[' | ']' | '=' => "parameters and expressions are not supported",
                    '/' => "block delete '/' is not supported",
                    _ => "unexpected character",
                };
                return Err(self.err(line, format!("'{c}': {what}")));
            }
        }
        Ok(words)
    }

    /// Executes one block. Returns true at program end (M2/M30).
    fn block(&mut self, words: &[Word], line: usize) -> Result<bool> {
        let mut motion: Option<(Mode, &str)> = None;
        let mut axes: [Option<f64>; 3] = [None; 3];
        let mut ij: [Option<f64>; 2] = [None; 2];
        let mut radius: Option<f64> = None;
        let mut feed: Option<&Word> = None;
        let mut end = false;
        let mut units_word: Option<&str> = None;
        let mut distance_word: Option<&str> = None;
        let mut seen: Vec<char> = Vec::new();

        for w in words {
            if !matches!(w.letter, 'G' | 'M') {
                if seen.contains(&w.letter) {
                    return Err(
                        self.err(line, format!("word '{}' repeated in one block", w.letter))
                    );
                }
                seen.push(w.letter);
            }
            match w.letter {
                'N' => {}
                'G' => {
                    let code = (w.value * 10.0).round() as i64;
                    if ((w.value * 10.0) - code as f64).abs() > 1e-6 {
                        return Err(self.err(line, format!("unsupported word '{}'", w.text)));
                    }
                    let new_motion = match code {
                        0 => Some(Mode::Rapid),
                        10 => Some(Mode::Linear),
                        20 => Some(Mode::Cw),
                        30 => Some(Mode::Ccw),
                        _ => None,
                    };
                    if let Some(m) = new_motion {
                        if let Some((_, prev)) = motion {
                            return Err(self.err(
                                line,
                                format!("two motion words '{prev}' and '{}' in one block", w.text),
                            ));
                        }
                        motion = Some((m, w.text.as_str()));
                        continue;
                    }
                    match code {
                        170 => {}
                        200 | 210 => {
                            if let Some(prev) = units_word {
                                return Err(self.err(
                                    line,
                                    format!("two unit words '{prev}' and '{}' in one block", w.text),
                                ));
                            }
                            units_word = Some(w.text.as_str());
                            self.unit = if code == 200 { 0.0254 } else { 1e-3 };
                        }
                        900 | 910 => {
                            if let Some(prev) = distance_word {
                                return Err(self.err(
                                    line,
                                    format!("two distance-mode words '{prev}' and '{}' in one block", w.text),
                                ));
                            }
                            distance_word = Some(w.text.as_str());
                            self.absolute = code == 900;
                        }
                        400 | 490 | 800 | 940 => {
                            self.warn(line, format!("'{}' ignored (cancel code / default mode)", w.text))
                        }
                        540..=590 if code % 10 == 0 => self.warn(
                            line,
                            format!(
                                "'{}' ignored: the program frame is placed by world_from_program",
                                w.text
                            ),
                        ),
                        610 | 640 | 980 | 990 => {
                            self.warn(line, format!("'{}' ignored (path control / cycle return)", w.text))
                        }
                        180 | 190 => {
                            return Err(self.err(
                                line,
                                format!("unsupported word '{}': only the XY plane (G17) is supported", w.text),
                            ))
                        }
                        _ => return Err(self.err(line, format!("unsupported word '{}'", w.text))),
                    }
                }
                'M' => {
                    let code = w.value.round() as i64;
                    if code == 2 || code == 30 {
                        end = true;
                    }
                    self.warn(line, format!("'{}' ignored (machine function)", w.text));
                }
                'T' => self.warn(line, format!("'{}' ignored (tool selection)", w.text)),
                'O' => self.warn(line, format!("'{}' ignored (program number)", w.text)),
                'S' => {
                    if w.value < 0.0 {
                        return Err(self.err(line, format!("negative spindle speed '{}'", w.text)));
                    }
                    self.spindle = Some(w.value * 2.0 * PI / 60.0);
                }
                'F' => feed = Some(w),
                'X' => axes[0] = Some(w.value),
                'Y' => axes[1] = Some(w.value),
                'Z' => axes[2] = Some(w.value),
                'I' => ij[0] = Some(w.value),
                'J' => ij[1] = Some(w.value),
                'R' => radius = Some(w.value),
                'K' => {
                    return Err(self.err(
                        line,
                        format!("unsupported word '{}': K is not an arc offset in the XY plane (G17)", w.text),
                    ))
                }
                'A' | 'B' | 'C' | 'U' | 'V' | 'W' => {
                    return Err(self.err(
                        line,
                        format!(
                            "unsupported word '{}': extra/rotary axes are not supported (fixed tool orientation)",
                            w.text
                        ),
                    ))
                }
                _ => return Err(self.err(line, format!("unsupported word '{}'", w.text))),
            }
        }

        // Feed after the units of this block are known (F is in units per minute).
        if let Some(w) = feed {
            if w.value <= 0.0 {
                return Err(self.err(line, format!("feed must be positive, got '{}'", w.text)));
            }
            self.feed = Some(w.value * self.unit / 60.0);
        }
        if let Some((m, _)) = motion {
            self.mode = Some(m);
        }
        let has_axes = axes.iter().any(Option::is_some);
        let has_arc_words = ij.iter().any(Option::is_some) || radius.is_some();
        if !has_axes && !has_arc_words {
            return Ok(end);
        }
        let Some(mode) = self.mode else {
            return Err(self.err(
                line,
                "coordinates without an active motion mode (G0/G1/G2/G3)".into(),
            ));
        };
        if has_arc_words && !matches!(mode, Mode::Cw | Mode::Ccw) {
            return Err(self.err(line, "I/J/R words outside a G2/G3 arc".into()));
        }
        let mut target = self.position;
        for (k, a) in axes.iter().enumerate() {
            if let Some(v) = a {
                if self.absolute {
                    target[k] = v * self.unit;
                } else {
                    target[k] += v * self.unit;
                }
            }
        }
        let feed = if mode == Mode::Rapid {
            None
        } else {
            match self.feed {
                Some(f) => Some(f),
                None => {
                    return Err(self.err(
                        line,
                        "feed move without a feed rate: no F word before the first G1/G2/G3".into(),
                    ))
                }
            }
        };
        let start = self.position;
        let kind = match mode {
            Mode::Rapid | Mode::Linear => {
                if (target - start).norm() < 1e-12 {
                    self.warn(line, "zero-length move ignored".into());
                    return Ok(end);
                }
                if mode == Mode::Rapid {
                    MotionKind::Rapid
                } else {
                    MotionKind::Linear
                }
            }
            Mode::Cw | Mode::Ccw => self.arc(mode, start, target, ij, radius, line)?,
        };
        self.blocks.push(MotionBlock {
            line,
            kind,
            start,
            end: target,
            feed,
            spindle_speed: self.spindle,
        });
        self.position = target;
        Ok(end)
    }

    fn arc(
        &self,
        mode: Mode,
        start: Vector3<f64>,
        end: Vector3<f64>,
        ij: [Option<f64>; 2],
        radius: Option<f64>,
        line: usize,
    ) -> Result<MotionKind> {
        let s2 = start.xy();
        let e2 = end.xy();
        let ccw = mode == Mode::Ccw;
        let tol = self.options.arc_radius_tolerance;
        let chord = (e2 - s2).norm();
        let center = match (ij, radius) {
            ([None, None], None) => {
                return Err(self.err(line, "arc without centre: give I/J or R".into()));
            }
            ([Some(_), _] | [_, Some(_)], Some(_)) => {
                return Err(self.err(line, "arc with both I/J and R".into()));
            }
            ([i, j], None) => s2 + Vector2::new(i.unwrap_or(0.0), j.unwrap_or(0.0)) * self.unit,
            ([None, None], Some(r_prog)) => {
                let r = r_prog * self.unit;
                if chord < 1e-12 {
                    return Err(self.err(
                        line,
                        format!("R-format arc with coincident start and end (R{r_prog}): a full circle needs I/J"),
                    ));
                }
                let half = 0.5 * chord;
                let h2 = r * r - half * half;
                if h2 < -(tol * (2.0 * r.abs() + tol)) {
                    return Err(self.err(
                        line,
                        format!(
                            "arc radius R{r_prog} too small for the chord of {:.6} (program units)",
                            chord / self.unit
                        ),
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
            return Err(self.err(
                line,
                "arc with zero radius (centre on the start point)".into(),
            ));
        }
        if (r1 - r0).abs() > tol {
            return Err(self.err(
                line,
                format!(
                    "arc radius mismatch: start radius {:.6}, end radius {:.6} (program units), difference {:.6} > tolerance {:.6}",
                    r0 / self.unit,
                    r1 / self.unit,
                    (r1 - r0).abs() / self.unit,
                    tol / self.unit
                ),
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
