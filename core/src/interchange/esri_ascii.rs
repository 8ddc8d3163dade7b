//! ESRI ASCII grids (`.asc`), the plain-text raster every GIS reads and writes: a header of
//! `ncols`, `nrows`, the lower-left corner (`xllcorner`/`yllcorner`, or `xllcenter`/
//! `yllcenter` for the centre of that cell), the cell size (`cellsize`, or `dx` and `dy` for
//! cells that are not square, as GDAL writes them) and an optional `NODATA_value`, then the
//! values row by row from the north.
//!
//! The reader takes the grid in one pass over the text and never holds more than `max_cells`
//! values: a larger grid is averaged down by blocks as it is read, and says so.

use std::fmt::Write as _;

use super::Raster;
use super::raster::Downsampler;

/// What is wrong with a grid file, and where.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("line {line}: {message}")]
pub struct GridError {
    /// 1-based line of the text.
    pub line: usize,
    /// What is wrong.
    pub message: String,
}

/// A grid read from a file, with what the reader did to it.
#[derive(Clone, Debug, PartialEq)]
pub struct ReadGrid {
    /// The grid (averaged down when the file's was larger than asked for).
    pub grid: Raster,
    /// Cells of the file that held the nodata value.
    pub nodata_cells: usize,
    /// Cells of the file averaged into each cell of `grid` along each side (1: as read).
    pub block: usize,
}

/// The value written for cells with no data.
pub const NODATA: f64 = -9999.0;

impl Raster {
    /// The grid as ESRI ASCII text: `cellsize` when the cells are square, else `dx`/`dy`;
    /// values with up to 6 decimals (micrometres), nodata as [`NODATA`].
    pub fn to_text(&self) -> String {
        let mut out = String::with_capacity(self.values.len() * 10 + 200);
        let _ = writeln!(out, "ncols {}", self.ncols);
        let _ = writeln!(out, "nrows {}", self.nrows);
        let _ = writeln!(out, "xllcorner {}", self.corner[0]);
        let _ = writeln!(out, "yllcorner {}", self.corner[1]);
        if self.cell[0] == self.cell[1] {
            let _ = writeln!(out, "cellsize {}", self.cell[0]);
        } else {
            let _ = writeln!(out, "dx {}", self.cell[0]);
            let _ = writeln!(out, "dy {}", self.cell[1]);
        }
        let _ = writeln!(out, "NODATA_value {NODATA}");
        for row in self.values.chunks(self.ncols.max(1)) {
            for (k, v) in row.iter().enumerate() {
                if k > 0 {
                    out.push(' ');
                }
                if v.is_finite() {
                    // Trailing zeros dropped: `12.5`, not `12.500000`.
                    let text = format!("{v:.6}");
                    let text = text.trim_end_matches('0').trim_end_matches('.');
                    out.push_str(if text == "-0" { "0" } else { text });
                } else {
                    let _ = write!(out, "{NODATA}");
                }
            }
            out.push('\n');
        }
        out
    }
}

/// Reads an ESRI ASCII grid. A grid of more than `max_cells` cells is averaged down by
/// square blocks (over the cells with data) while it is read, so that memory stays bounded
/// whatever the file says; [`ReadGrid::block`] tells by how much.
pub fn read(text: &str, max_cells: usize) -> Result<ReadGrid, GridError> {
    let mut words = Words::new(text);
    let header = read_header(&mut words)?;
    let Header {
        ncols,
        nrows,
        corner,
        cell,
        nodata,
    } = header;
    let mut out = Downsampler::new(ncols, nrows, max_cells);
    for r in 0..nrows {
        for i in 0..ncols {
            let Some((line, word)) = words.next() else {
                return Err(GridError {
                    line: words.line,
                    message: format!(
                        "the file ends after {} of its {} values (row {} of {})",
                        r * ncols + i,
                        ncols * nrows,
                        r + 1,
                        nrows
                    ),
                });
            };
            let v: f64 = word.parse().map_err(|_| GridError {
                line,
                message: format!("{word:?} is not a number"),
            })?;
            if nodata == Some(v) {
                out.add(i, r, None);
                continue;
            }
            if !v.is_finite() {
                return Err(GridError {
                    line,
                    message: format!(
                        "{word} is not a finite value (mark missing cells with NODATA_value)"
                    ),
                });
            }
            out.add(i, r, Some(v));
        }
    }
    if let Some((line, word)) = words.next() {
        return Err(GridError {
            line,
            message: format!("{word:?} after the last of the {} values", ncols * nrows),
        });
    }
    Ok(ReadGrid {
        nodata_cells: out.nodata_cells,
        block: out.block,
        grid: out.finish(corner, cell),
    })
}

/// A grid's header, checked.
struct Header {
    ncols: usize,
    nrows: usize,
    corner: [f64; 2],
    cell: [f64; 2],
    nodata: Option<f64>,
}

/// The header: key-value pairs up to the first number, each key once.
fn read_header(words: &mut Words<'_>) -> Result<Header, GridError> {
    const KEYS: [&str; 10] = [
        "ncols",
        "nrows",
        "xllcorner",
        "yllcorner",
        "xllcenter",
        "yllcenter",
        "cellsize",
        "dx",
        "dy",
        "nodata_value",
    ];
    let mut values: [Option<f64>; 10] = [None; 10];
    loop {
        let Some((line, word)) = words.peek() else {
            return Err(GridError {
                line: words.line,
                message: "the file ends before any value".into(),
            });
        };
        if word.parse::<f64>().is_ok() {
            break;
        }
        words.next();
        let Some(k) = KEYS.iter().position(|k| k.eq_ignore_ascii_case(word)) else {
            return Err(GridError {
                line,
                message: format!(
                    "{word} is not a key of an ESRI ASCII grid (ncols, nrows, xllcorner, yllcorner, cellsize, NODATA_value)"
                ),
            });
        };
        let value = words
            .next()
            .and_then(|(_, v)| v.parse::<f64>().ok())
            .filter(|v| v.is_finite())
            .ok_or_else(|| GridError {
                line,
                message: format!("{word} should be followed by a number"),
            })?;
        if values[k].replace(value).is_some() {
            return Err(GridError {
                line,
                message: format!("{word} is given twice"),
            });
        }
    }
    let line = words.line;
    let missing = |what: &str| GridError {
        line,
        message: format!("the header has no {what}"),
    };
    let count = |k: usize| -> Result<usize, GridError> {
        let v = values[k].ok_or_else(|| missing(KEYS[k]))?;
        if v >= 1.0 && v.fract() == 0.0 && v <= 1e9 {
            Ok(v as usize)
        } else {
            Err(GridError {
                line,
                message: format!("{} must be a whole number of at least 1, not {v}", KEYS[k]),
            })
        }
    };
    let (ncols, nrows) = (count(0)?, count(1)?);
    let cell = match (values[6], values[7], values[8]) {
        (Some(c), None, None) => [c, c],
        (None, Some(dx), Some(dy)) => [dx, dy],
        _ => return Err(missing("cellsize (or dx and dy)")),
    };
    if !(cell[0] > 0.0 && cell[1] > 0.0) {
        return Err(GridError {
            line,
            message: format!(
                "the cell size must be positive, not {} x {}",
                cell[0], cell[1]
            ),
        });
    }
    let corner = match (values[2], values[3], values[4], values[5]) {
        (Some(x), Some(y), None, None) => [x, y],
        (None, None, Some(x), Some(y)) => [x - cell[0] / 2.0, y - cell[1] / 2.0],
        _ => {
            return Err(missing(
                "lower-left corner (xllcorner and yllcorner, or xllcenter and yllcenter)",
            ));
        }
    };
    Ok(Header {
        ncols,
        nrows,
        corner,
        cell,
        nodata: values[9],
    })
}

/// The words of a text with their lines, one at a time.
struct Words<'a> {
    lines: std::iter::Enumerate<std::str::Lines<'a>>,
    current: std::str::SplitWhitespace<'a>,
    line: usize,
    peeked: Option<(usize, &'a str)>,
}

impl<'a> Words<'a> {
    fn new(text: &'a str) -> Self {
        Words {
            lines: text.lines().enumerate(),
            current: "".split_whitespace(),
            line: 1,
            peeked: None,
        }
    }

    fn peek(&mut self) -> Option<(usize, &'a str)> {
        if self.peeked.is_none() {
            self.peeked = self.advance();
        }
        self.peeked
    }

    fn advance(&mut self) -> Option<(usize, &'a str)> {
        loop {
            if let Some(w) = self.current.next() {
                return Some((self.line, w));
            }
            let (k, l) = self.lines.next()?;
            self.line = k + 1;
            self.current = l.split_whitespace();
        }
    }
}

impl<'a> Iterator for Words<'a> {
    type Item = (usize, &'a str);

    fn next(&mut self) -> Option<(usize, &'a str)> {
        self.peeked.take().or_else(|| self.advance())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn sample() -> Raster {
        Raster {
            ncols: 3,
            nrows: 2,
            corner: [100.0, 200.0],
            cell: [10.0, 10.0],
            values: vec![1.0, 2.5, f64::NAN, -4.0, 0.125, 6.0],
        }
    }

    #[test]
    fn a_grid_reads_back_as_written() {
        let g = sample();
        let text = g.to_text();
        assert!(text.starts_with("ncols 3\nnrows 2\nxllcorner 100\nyllcorner 200\ncellsize 10\nNODATA_value -9999\n1 2.5 -9999\n"), "{text}");
        let back = read(&text, 1000).unwrap();
        assert_eq!(back.nodata_cells, 1);
        assert_eq!(back.block, 1);
        assert_eq!(back.grid.corner, g.corner);
        assert_eq!(back.grid.cell, g.cell);
        for (a, b) in back.grid.values.iter().zip(&g.values) {
            assert!(a == b || (a.is_nan() && b.is_nan()), "{a} {b}");
        }
        // Cells that are not square are written as dx and dy.
        let wide = Raster {
            cell: [10.0, 5.0],
            ..sample()
        };
        let text = wide.to_text();
        assert!(text.contains("dx 10\ndy 5\n"));
        assert_eq!(read(&text, 1000).unwrap().grid.cell, [10.0, 5.0]);
    }

    #[test]
    fn cell_centres_and_a_large_grid_averaged_down() {
        let text = "NCOLS 4\nNROWS 2\nXLLCENTER 5\nYLLCENTER 5\nCELLSIZE 10\n1 3 5 7\n2 4 6 8\n";
        let g = read(text, 1000).unwrap().grid;
        assert_eq!(g.corner, [0.0, 0.0]);
        let small = read(text, 2).unwrap();
        assert_eq!(small.block, 2);
        assert_eq!((small.grid.ncols, small.grid.nrows), (2, 1));
        assert_eq!(small.grid.cell, [20.0, 20.0]);
        assert_eq!(small.grid.values, vec![2.5, 6.5]);
    }

    #[test]
    fn bad_grids_say_what_and_where() {
        let cases = [
            (
                "ncols 2\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1\n1 2\n3\n",
                "ends after 3 of its 4 values",
            ),
            (
                "ncols 2\nnrows 1\nxllcorner 0\nyllcorner 0\ncellsize 1\n1 2 3\n",
                "after the last",
            ),
            (
                "ncols 2\nnrows 1\nxllcorner 0\nyllcorner 0\ncellsize 1\n1 NaN\n",
                "not a finite value",
            ),
            (
                "ncols 2\nnrows 1\nxllcorner 0\nyllcorner 0\ncellsize 1\n1 x\n",
                "is not a number",
            ),
            (
                "ncols 2\nnrows 1\nxllcorner 0\nyllcorner 0\n1 2\n",
                "no cellsize",
            ),
            (
                "ncols 2.5\nnrows 1\nxllcorner 0\nyllcorner 0\ncellsize 1\n1 2\n",
                "whole number",
            ),
            ("ncols 2\nrows 1\n", "not a key"),
            ("ncols 2\nncols 2\n", "given twice"),
            (
                "ncols 2\nnrows 1\nxllcorner 0\nyllcorner 0\ncellsize -1\n1 2\n",
                "positive",
            ),
            ("", "ends before any value"),
        ];
        for (text, expected) in cases {
            let err = read(text, 100).unwrap_err();
            assert!(err.to_string().contains(expected), "{text:?}: {err}");
        }
        assert_eq!(
            read(
                "ncols 2\nnrows 1\nxllcorner 0\nyllcorner 0\ncellsize 1\n1 x\n",
                100
            )
            .unwrap_err()
            .line,
            6
        );
    }

    #[test]
    fn a_huge_header_is_read_in_bounded_memory() {
        // 20,000 x 20,000 promised, three values given: the reader stops at the end of the
        // text with an error, having held at most the cells asked for.
        let text = "ncols 20000\nnrows 20000\nxllcorner 0\nyllcorner 0\ncellsize 1\n1 2 3\n";
        let err = read(text, 10_000).unwrap_err();
        assert!(
            err.to_string()
                .contains("ends after 3 of its 400000000 values"),
            "{err}"
        );
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

        #[test]
        fn garbage_never_panics(bytes in prop::collection::vec(any::<u8>(), 0..400)) {
            let text = String::from_utf8_lossy(&bytes);
            let _ = read(&text, 1000);
            let _ = read(&format!("ncols 3\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1\n{text}"), 4);
        }
    }
}
