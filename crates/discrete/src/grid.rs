//! Grid maps: MovingAI `.map` files, inline rows, and neighbourhoods without corner cutting.
//!
//! A cell is `(x, y)` with `x` the column and `y` the row, 0-based (the MovingAI convention);
//! internally it is the index `y * width + x`. The map characters are MovingAI's: `.`, `G` and
//! `S` are passable, `@`, `O`, `T` and `W` are blocked; any other character is an error, and so
//! is a map of more than [`MAX_MAP_CELLS`] cells (`docs/limits.md`).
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

/// The most cells a map may have (`docs/limits.md`): `2^24`, a 4096 x 4096 map. The largest
/// MovingAI benchmark maps (the 1024 x 1024 street maps, 512 x 512 mazes and rooms) are far
/// below; the planners' per-cell tables then stay under a few hundred MB.
pub const MAX_MAP_CELLS: usize = 1 << 24;

/// The four side offsets.
const SIDES: [(i64, i64); 4] = [(1, 0), (-1, 0), (0, 1), (0, -1)];
/// The diagonal offsets.
const DIAGONALS: [(i64, i64); 4] = [(1, 1), (1, -1), (-1, 1), (-1, -1)];

impl Grid {
    /// A grid with every cell passable.
    ///
    /// # Errors
    /// [`DiscreteError::Invalid`] for a zero dimension or more than [`MAX_MAP_CELLS`] cells.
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
    /// [`DiscreteError::Parse`] naming `label`, the row and column of a ragged row or of a
    /// character that is not a MovingAI map character, or no rows.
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
            push_row(&mut passable, row, label, y + 1)?;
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
    /// [`DiscreteError::Parse`] naming `label`, the line and column of the first fault: a
    /// missing `type` line or a type other than `octile`, a bad count, a size over
    /// [`MAX_MAP_CELLS`], a ragged row, an unknown map character.
    pub fn parse_movingai(text: &str, label: impl AsRef<Path>) -> Result<Self> {
        let label = label.as_ref();
        // a UTF-8 byte-order mark is not part of the first line
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l.trim_end()));
        let mut width = None;
        let mut height = None;
        let mut map_line = None;
        let mut typed = false;
        let mut size_line = 0;
        for (no, line) in lines.by_ref() {
            let mut words = line.split_whitespace();
            match (words.next(), words.next(), words.next()) {
                (None, _, _) => continue,
                (Some("type"), Some("octile"), None) => typed = true,
                (Some("type"), Some(kind), None) => {
                    let col = line.find(kind).map_or(0, |c| c + 1);
                    return Err(parse_error(
                        label,
                        no,
                        col,
                        format!("map type {kind:?} is not supported (only `type octile`)"),
                    ));
                }
                (Some(key @ ("height" | "width")), Some(value), None) => {
                    let v: usize = value.parse().map_err(|_| {
                        let col = line.find(value).map(|c| c + 1).unwrap_or(0);
                        parse_error(label, no, col, format!("{key} {value:?} is not a count"))
                    })?;
                    size_line = no;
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
        // named at the line after the last, where it was still expected (line 0 named none)
        let map_line = map_line.ok_or_else(|| {
            parse_error(
                label,
                text.lines().count() + 1,
                0,
                "no `map` line before the end of the file",
            )
        })?;
        if !typed {
            return Err(parse_error(
                label,
                map_line,
                0,
                "no `type octile` line before `map` (the MovingAI header is type, height, width, map)",
            ));
        }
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
        check_size(width, height, label).map_err(|e| relocate(e, size_line))?;
        // never more than the text holds: a header may claim any size
        let mut passable = Vec::with_capacity((width * height).min(text.len()));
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
            push_row(&mut passable, line, label, no)?;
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
        // a cell off the map has no neighbours (9 on a 3 x 3 map was given 6; usize::MAX
        // overflowed)
        if cell >= self.passable.len() {
            return;
        }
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

/// Whether a character is one of MovingAI's map characters: `.`, `G`, `S` (passable), `@`, `O`,
/// `T`, `W` (blocked).
pub fn is_map_char(c: char) -> bool {
    matches!(c, '.' | 'G' | 'S' | '@' | 'O' | 'T' | 'W')
}

/// Appends one row's cells, refusing characters that are not map characters.
fn push_row(passable: &mut Vec<bool>, row: &str, label: &Path, line: usize) -> Result<()> {
    for (i, c) in row.chars().enumerate() {
        if !is_map_char(c) {
            return Err(parse_error(
                label,
                line,
                i + 1,
                format!("{c:?} is not a map character (. G S passable, @ O T W blocked)"),
            ));
        }
        passable.push(is_passable_char(c));
    }
    Ok(())
}

/// A size error placed at `line` (the later of the `height` and `width` lines).
fn relocate(e: DiscreteError, line: usize) -> DiscreteError {
    match e {
        DiscreteError::Parse {
            file,
            column,
            message,
            ..
        } => DiscreteError::Parse {
            file,
            line,
            column,
            message,
        },
        other => other,
    }
}

fn check_size(width: usize, height: usize, label: impl AsRef<Path>) -> Result<()> {
    let cells = width.checked_mul(height);
    if width == 0 || height == 0 {
        return Err(parse_error(
            label.as_ref(),
            0,
            0,
            format!("map size {width} x {height} is empty"),
        ));
    }
    if cells.is_none_or(|n| n > MAX_MAP_CELLS) {
        return Err(parse_error(
            label.as_ref(),
            0,
            0,
            format!(
                "map size {width} x {height} exceeds the cap of {MAX_MAP_CELLS} cells (see docs/limits.md)"
            ),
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

/// Reads a text file under the workspace's file-size cap (`cpnav_conformal::input`).
pub(crate) fn read_text(path: &Path) -> Result<String> {
    cpnav_conformal::input::read_text(path).map_err(|source| DiscreteError::Io {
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
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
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
            bucket: fields[0].trim().parse().map_err(|_| {
                parse_error(
                    label,
                    no,
                    1,
                    format!("{:?} is not a bucket number", fields[0]),
                )
            })?,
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
    fn a_byte_order_mark_is_not_part_of_the_first_line() {
        let map = "type octile\nheight 2\nwidth 3\nmap\n..@\n...\n";
        let plain = Grid::parse_movingai(map, "m.map").unwrap();
        let marked = Grid::parse_movingai(&format!("\u{feff}{map}"), "m.map").unwrap();
        assert_eq!(marked, plain);
        let scen = "version 1\n0\tm.map\t3\t2\t0\t0\t2\t1\t2.0\n";
        let marked = parse_scen(&format!("\u{feff}{scen}"), "s.scen").unwrap();
        assert_eq!(marked, parse_scen(scen, "s.scen").unwrap());
    }

    #[test]
    fn a_map_without_its_map_line_names_the_end_of_the_file() {
        // an empty file said "line 0, column 0"
        for (text, line) in [("", 1), ("type octile\nheight 2\nwidth 3\n", 4)] {
            let e = Grid::parse_movingai(text, "m.map").unwrap_err().to_string();
            assert!(
                e.starts_with(&format!("m.map: line {line}, column 0: no `map` line")),
                "{text:?}: {e}"
            );
        }
    }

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
    fn movingai_type_hex_missing_type_and_unknown_characters_are_errors() {
        let e = Grid::parse_movingai("type hex\nheight 1\nwidth 1\nmap\n.\n", "h.map")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("h.map") && e.contains("line 1") && e.contains("hex"),
            "{e}"
        );
        let e = Grid::parse_movingai("height 1\nwidth 1\nmap\n.\n", "t.map")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 3") && e.contains("type octile"), "{e}");
        let e = Grid::parse_movingai("type octile\nheight 1\nwidth 3\nmap\n.x.\n", "c.map")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("line 5") && e.contains("column 2") && e.contains("'x'"),
            "{e}"
        );
        let e = Grid::from_rows(&["..", ".#"], "<rows>")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 2") && e.contains("column 2"), "{e}");
        let all =
            Grid::parse_movingai("type octile\nheight 1\nwidth 7\nmap\n.GS@OTW\n", "m").unwrap();
        let passable: Vec<bool> = (0..7).map(|x| all.is_passable(x, 0)).collect();
        assert_eq!(passable, [true, true, true, false, false, false, false]);
    }

    #[test]
    fn movingai_header_65535_x_65535_is_refused_before_any_allocation() {
        let e = Grid::parse_movingai("type octile\nheight 65535\nwidth 65535\nmap\n", "big.map")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("big.map") && e.contains("line 3") && e.contains("cap"),
            "{e}"
        );
        // within the cap, a header that claims more rows than the text holds allocates
        // only what the text holds and reports the missing rows
        let e = Grid::parse_movingai("type octile\nheight 4096\nwidth 4096\nmap\n", "tall.map")
            .unwrap_err()
            .to_string();
        assert!(e.contains("0 rows, height is 4096"), "{e}");
    }

    #[test]
    fn scen_errors_name_the_field() {
        let e = parse_scen("version 1\n0\tm\t3\t3\t0\t0\t1\tx\t1.0\n", "s.scen")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 2") && e.contains("column 8"), "{e}");
    }
}
