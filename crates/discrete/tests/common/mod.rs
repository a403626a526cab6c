//! Shared test support: a raw problem description, an independent brute-force space-time
//! Dijkstra over `(x, y, t)` and an independent plan checker, both written straight from the
//! semantics of `docs/discrete.md` (no crate code but the problem constructor).

use cpnav_conformal::{CalibratedScores, ConfidenceForm, ConfidenceLevels, ScoreTable};
use cpnav_discrete::{Connectivity, DiscObstacle, GoalMode, Grid, MinConfidence, Problem};
use std::cmp::Ordering;
use std::collections::{BinaryHeap, HashMap};

/// A problem as plain data.
#[derive(Debug, Clone)]
pub struct Spec {
    pub width: usize,
    pub height: usize,
    /// `blocked[y][x]`
    pub blocked: Vec<Vec<bool>>,
    pub eight: bool,
    pub start: (usize, usize),
    pub goal: (usize, usize),
    pub robot_radius: f64,
    pub horizon: usize,
    /// `scores[j][t - 1]`
    pub scores: Vec<Vec<f64>>,
    pub levels: Vec<f64>,
    /// `None` = auto
    pub c_min: Option<f64>,
    pub gamma: f64,
    pub stay: bool,
    pub paper: bool,
    /// (radius, path)
    pub obstacles: Vec<(f64, Vec<[f64; 2]>)>,
}

impl Spec {
    pub fn problem(&self) -> Problem {
        let rows: Vec<String> = self
            .blocked
            .iter()
            .map(|r| r.iter().map(|&b| if b { '@' } else { '.' }).collect())
            .collect();
        Problem {
            grid: Grid::from_rows(&rows, "<spec>").unwrap(),
            connectivity: if self.eight {
                Connectivity::Eight
            } else {
                Connectivity::Four
            },
            start: self.start,
            goal: self.goal,
            robot_radius: self.robot_radius,
            horizon: self.horizon,
            scores: CalibratedScores::new(&ScoreTable::from_rows(&self.scores).unwrap()),
            levels: ConfidenceLevels::new(&self.levels).unwrap(),
            min_confidence: self.c_min.map_or(MinConfidence::Auto, MinConfidence::Value),
            gamma: self.gamma,
            goal_mode: if self.stay {
                GoalMode::Stay
            } else {
                GoalMode::Arrive
            },
            obstacles: self
                .obstacles
                .iter()
                .map(|(r, p)| DiscObstacle {
                    radius: *r,
                    path: p.clone(),
                })
                .collect(),
            form: if self.paper {
                ConfidenceForm::Paper
            } else {
                ConfidenceForm::FiniteSample
            },
        }
    }

    fn free(&self, x: i64, y: i64) -> bool {
        x >= 0
            && y >= 0
            && (x as usize) < self.width
            && (y as usize) < self.height
            && !self.blocked[y as usize][x as usize]
    }

    pub fn clearance(&self, x: usize, y: usize, t: usize) -> f64 {
        let mut m = f64::INFINITY;
        for (r, path) in &self.obstacles {
            let p = path[t.min(path.len() - 1)];
            let (dx, dy) = (x as f64 - p[0], y as f64 - p[1]);
            let d = (dx * dx + dy * dy).sqrt() - r;
            if d < m {
                m = d;
            }
        }
        m - self.robot_radius
    }

    /// `c(s, t)` by a linear count over the raw column.
    pub fn confidence(&self, x: usize, y: usize, t: usize) -> f64 {
        let k = self.scores[0].len();
        let col = t.min(k).max(1) - 1;
        let d = self.clearance(x, y, t);
        let count = self.scores.iter().filter(|row| row[col] <= d).count();
        let n = self.scores.len();
        let den = if self.paper { n } else { n + 1 };
        count as f64 / den as f64
    }

    /// The largest configured level `<= c(s, t)`.
    pub fn level(&self, x: usize, y: usize, t: usize) -> Option<f64> {
        let c = self.confidence(x, y, t);
        self.levels
            .iter()
            .copied()
            .filter(|&l| l <= c)
            .fold(None, |best: Option<f64>, l| {
                Some(best.map_or(l, |b| b.max(l)))
            })
    }

    pub fn admissible(&self, x: usize, y: usize, t: usize, c_min: f64) -> bool {
        self.free(x as i64, y as i64) && self.level(x, y, t).is_some_and(|l| l >= c_min)
    }

    pub fn start_ok(&self) -> bool {
        let d = self.clearance(self.start.0, self.start.1, 0);
        self.free(self.start.0 as i64, self.start.1 as i64)
            && self.free(self.goal.0 as i64, self.goal.1 as i64)
            && d >= 0.0
    }

    /// All actions from `(x, y)`: the wait, side moves, and diagonals without corner cutting.
    pub fn actions(&self, x: usize, y: usize) -> Vec<(usize, usize)> {
        let mut out = Vec::new();
        for dy in -1i64..=1 {
            for dx in -1i64..=1 {
                let (nx, ny) = (x as i64 + dx, y as i64 + dy);
                if !self.free(nx, ny) {
                    continue;
                }
                let diagonal = dx != 0 && dy != 0;
                if diagonal
                    && (!self.eight
                        || !self.free(x as i64 + dx, y as i64)
                        || !self.free(x as i64, y as i64 + dy))
                {
                    continue;
                }
                out.push((nx as usize, ny as usize));
            }
        }
        out
    }

    fn goal_ok(&self, k: usize, c_min: f64) -> bool {
        !self.stay
            || (k.max(1)..=self.horizon)
                .all(|t| self.admissible(self.goal.0, self.goal.1, t, c_min))
    }

    fn step(&self, level: f64) -> (f64, f64) {
        ((1.0 - self.gamma) - self.gamma * level.ln(), -level.ln())
    }

    /// Brute-force Dijkstra over every `(x, y, t)`, lexicographic in `(J, S)`. Returns
    /// `(J, S, arrival)` of the optimum, or `None` when no plan exists.
    pub fn oracle(&self, c_min: f64) -> Option<(f64, f64, usize)> {
        #[derive(PartialEq)]
        struct Item(f64, f64, usize, usize, usize);
        impl Eq for Item {}
        impl PartialOrd for Item {
            fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
                Some(self.cmp(o))
            }
        }
        impl Ord for Item {
            fn cmp(&self, o: &Self) -> Ordering {
                (o.0.total_cmp(&self.0)).then(o.1.total_cmp(&self.1))
            }
        }
        let mut best: HashMap<(usize, usize, usize), (f64, f64)> = HashMap::new();
        let mut heap = BinaryHeap::new();
        heap.push(Item(0.0, 0.0, self.start.0, self.start.1, 0));
        best.insert((self.start.0, self.start.1, 0), (0.0, 0.0));
        let mut done = std::collections::HashSet::new();
        while let Some(Item(j, s, x, y, t)) = heap.pop() {
            if !done.insert((x, y, t)) {
                continue;
            }
            if (x, y) == self.goal && self.goal_ok(t, c_min) {
                return Some((j, s, t));
            }
            if t == self.horizon {
                continue;
            }
            for (nx, ny) in self.actions(x, y) {
                if !self.admissible(nx, ny, t + 1, c_min) {
                    continue;
                }
                let (wj, ws) = self.step(self.level(nx, ny, t + 1).unwrap());
                let cand = (j + wj, s + ws);
                let key = (nx, ny, t + 1);
                let better = best
                    .get(&key)
                    .is_none_or(|&(bj, bs)| cand.0 < bj || (cand.0 == bj && cand.1 < bs));
                if better {
                    best.insert(key, cand);
                    heap.push(Item(cand.0, cand.1, nx, ny, t + 1));
                }
            }
        }
        None
    }

    /// The earliest arrival time of any plan at `c_min` (space-time BFS).
    pub fn earliest_arrival(&self, c_min: f64) -> Option<usize> {
        let mut frontier = vec![self.start];
        for t in 0..=self.horizon {
            if frontier.contains(&self.goal) && self.goal_ok(t, c_min) {
                return Some(t);
            }
            if t == self.horizon {
                break;
            }
            let mut next = Vec::new();
            for &(x, y) in &frontier {
                for n in self.actions(x, y) {
                    if self.admissible(n.0, n.1, t + 1, c_min) && !next.contains(&n) {
                        next.push(n);
                    }
                }
            }
            frontier = next;
        }
        None
    }

    /// The `c_min` the contract asks for: the fixed value, or under auto the highest level
    /// with a plan (by trying every level), with the lowest level when none has one.
    pub fn resolved_c_min(&self) -> f64 {
        match self.c_min {
            Some(c) => c,
            None => {
                let mut levels = self.levels.clone();
                levels.sort_by(|a, b| b.total_cmp(a));
                levels
                    .iter()
                    .copied()
                    .find(|&l| self.earliest_arrival(l).is_some())
                    .unwrap_or(*levels.last().unwrap())
            }
        }
    }

    /// Checks a returned plan directly; returns `(J, S)`.
    pub fn check_plan(&self, path: &[(usize, usize)], c_min: f64) -> Result<(f64, f64), String> {
        if path.first() != Some(&self.start) {
            return Err("does not start at the start".into());
        }
        if path.last() != Some(&self.goal) {
            return Err("does not end at the goal".into());
        }
        let k = path.len() - 1;
        if k > self.horizon {
            return Err(format!("k = {k} > T = {}", self.horizon));
        }
        let (mut j, mut s) = (0.0, 0.0);
        for t in 1..=k {
            let (a, b) = (path[t - 1], path[t]);
            if !self.actions(a.0, a.1).contains(&b) {
                return Err(format!("{a:?} -> {b:?} at t = {t} is not an action"));
            }
            if !self.admissible(b.0, b.1, t, c_min) {
                return Err(format!("{b:?} at t = {t} is not admissible"));
            }
            let (wj, ws) = self.step(self.level(b.0, b.1, t).unwrap());
            j += wj;
            s += ws;
        }
        if !self.goal_ok(k, c_min) {
            return Err("the goal does not stay admissible".into());
        }
        Ok((j, s))
    }
}
