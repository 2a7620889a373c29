//! Hershey single-stroke fonts in the `.jhf` format.
//!
//! Parsed here because the format is a few lines of code and the crates that read it bring
//! nothing more; the script simplex font ships in `assets/fonts/scripts.jhf`.

use std::collections::HashMap;

/// One glyph: its left and right bearings and its strokes (font units, y down).
#[derive(Debug, Clone, PartialEq)]
pub struct Glyph {
    pub left: f64,
    pub right: f64,
    pub strokes: Vec<Vec<(f64, f64)>>,
}

/// A font: glyphs for the characters it has.
#[derive(Debug, Clone)]
pub struct HersheyFont {
    glyphs: HashMap<char, Glyph>,
}

/// Hershey's script simplex, embedded.
pub const SCRIPT_SIMPLEX: &str = include_str!("../../../assets/fonts/scripts.jhf");

/// Coordinates are letters: value = byte − b'R'.
fn coord(b: u8) -> f64 {
    b as f64 - b'R' as f64
}

impl HersheyFont {
    /// Parses a `.jhf` file whose glyphs, one a line, stand for the characters from ' ' on.
    pub fn parse(text: &str) -> Result<Self, String> {
        let mut glyphs = HashMap::new();
        for (index, line) in text.lines().filter(|l| !l.trim().is_empty()).enumerate() {
            let bytes = line.as_bytes();
            let bad = |what: &str| format!("font line {}: {what}", index + 1);
            if bytes.len() < 10 {
                return Err(bad("too short for a glyph"));
            }
            let count: usize = line[5..8]
                .trim()
                .parse()
                .map_err(|_| bad("bad vertex count"))?;
            let data = &bytes[8..];
            if data.len() < 2 * count {
                return Err(bad("fewer coordinates than the vertex count"));
            }
            let (left, right) = (coord(data[0]), coord(data[1]));
            let mut strokes = vec![Vec::new()];
            for pair in data[2..2 * count].chunks(2) {
                if pair == b" R" {
                    strokes.push(Vec::new());
                } else {
                    strokes
                        .last_mut()
                        .unwrap()
                        .push((coord(pair[0]), coord(pair[1])));
                }
            }
            strokes.retain(|s| !s.is_empty());
            let c =
                char::from_u32(32 + index as u32).ok_or_else(|| bad("past the character range"))?;
            glyphs.insert(
                c,
                Glyph {
                    left,
                    right,
                    strokes,
                },
            );
        }
        Ok(Self { glyphs })
    }

    /// The embedded script simplex font.
    pub fn script_simplex() -> Self {
        Self::parse(SCRIPT_SIMPLEX).expect("the embedded font parses")
    }

    pub fn glyph(&self, c: char) -> Option<&Glyph> {
        self.glyphs.get(&c)
    }

    /// The font's x-height (font units): from the baseline up to the top of 'x'.
    pub fn x_height(&self) -> f64 {
        let top = self.glyphs.get(&'x').map_or(-5.0, |g| {
            g.strokes
                .iter()
                .flatten()
                .map(|p| p.1)
                .fold(f64::INFINITY, f64::min)
        });
        BASELINE - top
    }
}

/// Baseline of the Hershey fonts' coordinate system (font units, y down).
pub const BASELINE: f64 = 9.0;
