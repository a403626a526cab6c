//! Grid maps: MovingAI `.map` files, inline rows, and neighbourhoods without corner cutting.
//!
//! A cell is `(x, y)` with `x` the column and `y` the row, 0-based (the MovingAI convention);
//! internally it is the index `y * width + x`. Passable characters are `.`, `G` and `S`; every
//! other character (`@`, `O`, `T`, `W`, ...) is blocked.
//!
//! ```text
//! 4-connected: the side cells          8-connected: also a diagonal whose two
//!      N                                side cells are both passable
//!    W . E                              (no corner cutting)
//!      S
//! ```

use crate::error::{DiscreteError, Result};
use std::path::{Path, PathBuf};

/// Which moves a grid allows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Connectivity {
    /// The four side cells.
    Four,
    /// The side cells and the diagonals whose two side cells are passable.
    Eight,
}

impl Connectivity {
    /// From the scenario value `4` or `8`.
    pub fn from_number(n: i64) -> Option<Self> {
        match n {
            4 => Some(Connectivity::Four),
            8 => Some(Connectivity::Eight),
            _ => None,
        }
    }
}

/// A static occupancy grid.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Grid {
    width: usize,
    height: usize,
    passable: Vec<bool>,
}

/// The four side offsets.
const SIDES: [(i64, i64); 4] = [(1, 0), (-1, 0), (0, 1), (0, -1)];
/// The diagonal offsets.
const DIAGONALS: [(i64, i64); 4] = [(1, 1), (1, -1), (-1, 1), (-1, -1)];

impl Grid {
    /// A grid with every cell passable.
    ///
    /// # Errors
    /// [`DiscreteError::Invalid`] for a zero dimension or one over `u32::MAX` cells.
    pub fn open(width: usize, height: usize) -> Result<Self> {
        check_size(width, height, "<grid>")?;
        Ok(Self {
            width,
            height,
            passable: vec![true; width * height],
        })
    }

    /// Builds a grid from rows of map characters (row 0 first).
    ///
    /// # Errors
    /// [`DiscreteError::Parse`] naming `label`, the row and column of a ragged row, or no rows.
    ///
    /// # Example
    /// ```
    /// use cpnav_discrete::Grid;
    /// let g = Grid::from_rows(&["..@", "...", "S.G"], "<rows>")?;
    /// assert_eq!((g.width(), g.height()), (3, 3));
    /// assert!(!g.is_passable(2, 0) && g.is_passable(0, 2));
    /// # Ok::<(), cpnav_discrete::DiscreteError>(())
    /// ```
    pub fn from_rows<S: AsRef<str>>(rows: &[S], label: impl AsRef<Path>) -> Result<Self> {
        let label = label.as_ref();
        let height = rows.len();
        let width = rows
            .first()
            .map(|r| r.as_ref().chars().count())
            .unwrap_or(0);
        if height == 0 || width == 0 {
            return Err(parse_error(
                label,
                0,
                0,
                "a map needs at least one non-empty row",
            ));
        }
        check_size(width, height, label)?;
        let mut passable = Vec::with_capacity(width * height);
        for (y, row) in rows.iter().enumerate() {
            let row = row.as_ref();
            let n = row.chars().count();
            if n != width {
                return Err(parse_error(
                    label,
                    y + 1,
                    0,
                    format!("row {y} has {n} cells, row 0 has {width}"),
                ));
            }
            passable.extend(row.chars().map(is_passable_char));
        }
        Ok(Self {
            width,
            height,
            passable,
        })
    }

    /// Parses a MovingAI `.map` text (`type octile`, `height H`, `width W`, `map`, then H rows).
    ///
    /// # Errors
    /// [`DiscreteError::Parse`] naming `label`, the line and column of the first fault.
    pub fn parse_movingai(text: &str, label: impl AsRef<Path>) -> Result<Self> {
        let label = label.as_ref();
        let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l.trim_end()));
        let mut width = None;
        let mut height = None;
        let mut map_line = None;
        for (no, line) in lines.by_ref() {
            let mut words = line.split_whitespace();
            match (words.next(), words.next(), words.next()) {
                (None, _, _) => continue,
                (Some("type"), Some(_), None) => {}
                (Some(key @ ("height" | "width")), Some(value), None) => {
                    let v: usize = value.parse().map_err(|_| {
                        let col = line.find(value).map(|c| c + 1).unwrap_or(0);
                        parse_error(label, no, col, format!("{key} {value:?} is not a count"))
                    })?;
                    if key == "height" {
                        height = Some(v);
                    } else {
                        width = Some(v);
                    }
                }
                (Some("map"), None, None) => {
                    map_line = Some(no);
                    break;
                }
                _ => {
                    return Err(parse_error(
                        label,
                        no,
                        1,
                        format!("expected `type`, `height`, `width` or `map`, found {line:?}"),
                    ));
                }
            }
        }
        let map_line = map_line.ok_or_else(|| parse_error(label, 0, 0, "no `map` line"))?;
        let (width, height) = match (width, height) {
            (Some(w), Some(h)) => (w, h),
            _ => {
                return Err(parse_error(
                    label,
                    map_line,
                    0,
                    "`height` and `width` must come before `map`",
                ));
            }
        };
        check_size(width, height, label)?;
        let mut passable = Vec::with_capacity(width * height);
        let mut rows = 0;
        for (no, line) in lines {
            if rows == height {
                if line.trim().is_empty() {
                    continue;
                }
                return Err(parse_error(
                    label,
                    no,
                    1,
                    format!("more than height = {height} rows"),
                ));
            }
            let n = line.chars().count();
            if n != width {
                return Err(parse_error(
                    label,
                    no,
                    n.min(width) + 1,
                    format!("row has {n} cells, width is {width}"),
                ));
            }
            passable.extend(line.chars().map(is_passable_char));
            rows += 1;
        }
        if rows != height {
            return Err(parse_error(
                label,
                map_line + rows + 1,
                0,
                format!("{rows} rows, height is {height}"),
            ));
        }
        Ok(Self {
            width,
            height,
            passable,
        })
    }

    /// Reads a MovingAI `.map` file.
    ///
    /// # Errors
    /// [`DiscreteError::Io`] or [`DiscreteError::Parse`].
    pub fn read_movingai(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let text = read_text(path)?;
        Self::parse_movingai(&text, path)
    }

    /// Number of columns.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Number of rows.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.passable.len()
    }

    /// Always false (a grid has at least one cell).
    pub fn is_empty(&self) -> bool {
        self.passable.is_empty()
    }

    /// The cell index of `(x, y)`, if inside the grid.
    pub fn index(&self, x: i64, y: i64) -> Option<usize> {
        (x >= 0 && y >= 0 && (x as usize) < self.width && (y as usize) < self.height)
            .then(|| y as usize * self.width + x as usize)
    }

    /// The `(x, y)` of a cell index.
    pub fn coords(&self, cell: usize) -> (usize, usize) {
        (cell % self.width, cell / self.width)
    }

    /// Whether `(x, y)` is inside and passable.
    pub fn is_passable(&self, x: i64, y: i64) -> bool {
        self.index(x, y).is_some_and(|c| self.passable[c])
    }

    /// Whether the cell with this index is passable.
    pub fn cell_passable(&self, cell: usize) -> bool {
        self.passable.get(cell).copied().unwrap_or(false)
    }

    /// Blocks or frees a cell (ignored outside the grid).
    pub fn set_passable(&mut self, x: i64, y: i64, passable: bool) {
        if let Some(c) = self.index(x, y) {
            self.passable[c] = passable;
        }
    }

    /// Calls `f(neighbour, is_diagonal)` for every neighbour of a passable `cell` (moves only,
    /// not the wait).
    pub fn for_each_neighbour(
        &self,
        cell: usize,
        connectivity: Connectivity,
        mut f: impl FnMut(usize, bool),
    ) {
        let (x, y) = self.coords(cell);
        let (x, y) = (x as i64, y as i64);
        for (dx, dy) in SIDES {
            if let Some(n) = self.index(x + dx, y + dy).filter(|&n| self.passable[n]) {
                f(n, false);
            }
        }
        if connectivity == Connectivity::Eight {
            for (dx, dy) in DIAGONALS {
                if self.is_passable(x + dx, y)
                    && self.is_passable(x, y + dy)
                    && let Some(n) = self.index(x + dx, y + dy).filter(|&n| self.passable[n])
                {
                    f(n, true);
                }
            }
        }
    }

    /// The neighbours of `cell` as a vector (see [`Grid::for_each_neighbour`]).
    pub fn neighbours(&self, cell: usize, connectivity: Connectivity) -> Vec<usize> {
        let mut v = Vec::with_capacity(8);
        self.for_each_neighbour(cell, connectivity, |n, _| v.push(n));
        v
    }
}

/// Whether a map character is passable: `.`, `G` or `S`.
pub fn is_passable_char(c: char) -> bool {
    matches!(c, '.' | 'G' | 'S')
}

fn check_size(width: usize, height: usize, label: impl AsRef<Path>) -> Result<()> {
    if width == 0
        || height == 0
        || width
            .checked_mul(height)
            .is_none_or(|n| n > u32::MAX as usize)
    {
        return Err(parse_error(
            label.as_ref(),
            0,
            0,
            format!("map size {width} x {height} is empty or too large"),
        ));
    }
    Ok(())
}

pub(crate) fn parse_error(
    file: &Path,
    line: usize,
    column: usize,
    message: impl Into<String>,
) -> DiscreteError {
    DiscreteError::Parse {
        file: file.to_path_buf(),
        line,
        column,
        message: message.into(),
    }
}

pub(crate) fn read_text(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|source| DiscreteError::Io {
        file: path.to_path_buf(),
        source,
    })
}

/// One row of a MovingAI `.scen` file.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenEntry {
    /// The bucket number.
    pub bucket: u32,
    /// The map name as written.
    pub map: String,
    /// Map width and height as written.
    pub size: (usize, usize),
    /// Start `(x, y)`.
    pub start: (usize, usize),
    /// Goal `(x, y)`.
    pub goal: (usize, usize),
    /// The octile optimal length (diagonal `sqrt 2`, no corner cutting).
    pub optimal_length: f64,
}

/// Parses a MovingAI `.scen` text (`version 1`, then tab-separated rows).
///
/// # Errors
/// [`DiscreteError::Parse`] naming `label`, the line and the column (1-based field number).
pub fn parse_scen(text: &str, label: impl AsRef<Path>) -> Result<Vec<ScenEntry>> {
    let label = label.as_ref();
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let no = i + 1;
        let line = line.trim_end();
        if line.trim().is_empty() || (out.is_empty() && line.starts_with("version")) {
            continue;
        }
        let fields: Vec<&str> = line.split('\t').collect();
        if fields.len() != 9 {
            return Err(parse_error(
                label,
                no,
                0,
                format!("{} tab-separated fields, expected 9", fields.len()),
            ));
        }
        let num = |k: usize| -> Result<usize> {
            fields[k].trim().parse().map_err(|_| {
                parse_error(label, no, k + 1, format!("{:?} is not a count", fields[k]))
            })
        };
        let length: f64 = fields[8]
            .trim()
            .parse()
            .ok()
            .filter(|x: &f64| x.is_finite() && *x >= 0.0)
            .ok_or_else(|| parse_error(label, no, 9, format!("{:?} is not a length", fields[8])))?;
        out.push(ScenEntry {
            bucket: num(0)? as u32,
            map: fields[1].to_string(),
            size: (num(2)?, num(3)?),
            start: (num(4)?, num(5)?),
            goal: (num(6)?, num(7)?),
            optimal_length: length,
        });
    }
    Ok(out)
}

/// Reads a MovingAI `.scen` file.
///
/// # Errors
/// [`DiscreteError::Io`] or [`DiscreteError::Parse`].
pub fn read_scen(path: impl AsRef<Path>) -> Result<Vec<ScenEntry>> {
    let path: PathBuf = path.as_ref().to_path_buf();
    let text = read_text(&path)?;
    parse_scen(&text, &path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_corner_cutting() {
        let g = Grid::from_rows(&[".@.", "...", "..."], "t").unwrap();
        let c = g.index(0, 1).unwrap();
        let mut n: Vec<_> = g.neighbours(c, Connectivity::Eight);
        n.sort_unstable();
        // (1,0) is blocked, so (0,1)->(1,0) is impossible and (0,1)->(1,2) is a diagonal
        let want: Vec<usize> = [(0, 0), (1, 1), (0, 2), (1, 2)]
            .iter()
            .map(|&(x, y)| g.index(x, y).unwrap())
            .collect();
        let mut want = want;
        want.sort_unstable();
        assert_eq!(n, want);
        let corner = g.index(0, 0).unwrap();
        // (0,0) -> (1,1) needs (1,0) passable: it is not
        assert_eq!(
            g.neighbours(corner, Connectivity::Eight),
            vec![g.index(0, 1).unwrap()]
        );
    }

    #[test]
    fn map_errors_name_line_and_column() {
        let bad = "type octile\nheight 2\nwidth 3\nmap\n...\n..\n";
        let e = Grid::parse_movingai(bad, "m.map").unwrap_err().to_string();
        assert!(e.contains("m.map") && e.contains("line 6"), "{e}");
        let bad = "type octile\nheight x\nwidth 3\nmap\n";
        let e = Grid::parse_movingai(bad, "m.map").unwrap_err().to_string();
        assert!(e.contains("line 2") && e.contains("column 8"), "{e}");
        assert!(Grid::parse_movingai("type octile\nheight 1\nwidth 1\nmap\n", "m").is_err());
        let ok = Grid::parse_movingai("type octile\nheight 1\nwidth 2\nmap\n.T\n", "m").unwrap();
        assert!(ok.is_passable(0, 0) && !ok.is_passable(1, 0));
    }

    #[test]
    fn scen_errors_name_the_field() {
        let e = parse_scen("version 1\n0\tm\t3\t3\t0\t0\t1\tx\t1.0\n", "s.scen")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 2") && e.contains("column 8"), "{e}");
    }
}
