//! MCAP logs that open and play in [Foxglove](https://foxglove.dev).
//!
//! Every scene channel carries `foxglove.SceneUpdate` messages in JSON (schema encoding
//! `jsonschema`, schema text generated from Foxglove's message definitions in [`schema`]), so
//! Foxglove's 3D panel draws them; the `/metrics` channel carries one flat JSON object per step
//! for the Plot panel. Log times follow the plan's steps: step `t` is logged at
//! `t * Clock::step_ns` nanoseconds, so the run plays at the clock's rate.
//!
//! | topic | schema | messages |
//! |---|---|---|
//! | `/map` | `foxglove.SceneUpdate` | 1 (blocked cells or static obstacles, bounds, the crowd run's start, goal) |
//! | `/obstacles` | `foxglove.SceneUpdate` | one per step (true or predicted discs, conformal discs) |
//! | `/pedestrians` | `foxglove.SceneUpdate` | one per step (crowd run: the true pedestrians) |
//! | `/predictions` | `foxglove.SceneUpdate` | one per step (closed loop with snapshots; crowd run with forecasts) |
//! | `/tree` | `foxglove.SceneUpdate` | one per step (closed loop with snapshots) |
//! | `/path` | `foxglove.SceneUpdate` | one per step (the plan and the trail so far) |
//! | `/robot` | `foxglove.SceneUpdate` | one per step |
//! | `/metrics` | `cpnav.PlanMetrics` / `cpnav.ClosedLoopMetrics` / `cpnav.CrowdMetrics` | one per step |
//!
//! The writers: [`write_grid_plan`] (`cpnav plan --mcap`), [`write_closed_loop`]
//! (`cpnav rrt --mcap`) and [`write_crowd_run`] (`cpnav crowd --mcap`).
//!
//! The writer uses the `mcap` crate without compression (no zstd or lz4 in the build); files
//! are chunked and indexed, so Foxglove seeks in them.

mod crowd;
mod scene;
pub mod schema;

pub use crowd::write_crowd_run;
pub use scene::{Rgba, SceneBuilder};

use crate::VizError;
use cpnav_discrete::{PathReport, Problem};
use cpnav_sampling::{RunReport, Scenario, StaticShape};
use serde_json::{Value, json};
use std::collections::BTreeMap;
use std::io::{BufWriter, Seek, Write};
use std::path::Path;

/// Log time per plan step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Clock {
    /// Nanoseconds of log time per step.
    pub step_ns: u64,
}

impl Clock {
    /// `seconds` of log time per step.
    pub fn seconds_per_step(seconds: f64) -> Self {
        Self {
            step_ns: (seconds.max(0.0) * 1e9).round() as u64,
        }
    }

    /// The log time of step `t` (negative steps at 0).
    pub fn at(self, t: i64) -> u64 {
        (t.max(0) as u64).saturating_mul(self.step_ns)
    }
}

impl Default for Clock {
    /// 0.4 s per step (the ETH/UCY frame interval of the predictors).
    fn default() -> Self {
        Self::seconds_per_step(0.4)
    }
}

/// A channel of an [`McapLog`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Channel(u16);

/// An MCAP file being written: JSON messages on channels with JSON schemas.
pub struct McapLog<W: Write + Seek> {
    writer: mcap::Writer<W>,
    file: String,
    sequence: u32,
    schemas: BTreeMap<String, u16>,
    /// [`McapLog::create`]'s temporary file and the path it becomes (after `writer`, so that
    /// a log dropped unfinished is removed after the writer's own drop wrote to it).
    replace: Option<Replace>,
}

/// A temporary file beside `dest` that replaces it in one rename once complete, so that a
/// reader never sees a half-written log and two runs writing one path leave one whole log
/// (the last to finish); removed if the log is dropped unfinished (a process killed while
/// writing leaves it: `.cpnav-PID-N.mcap.tmp`).
struct Replace {
    temp: std::path::PathBuf,
    dest: std::path::PathBuf,
    done: bool,
}

impl Drop for Replace {
    fn drop(&mut self) {
        if !self.done {
            let _ = std::fs::remove_file(&self.temp);
        }
    }
}

/// Creates a new temporary file beside `dest`: hidden, named after this process (not after
/// `dest`, so that any name that fits the file system fits), with `dest`'s permissions and, where
/// allowed, its owner when `dest` exists.
fn temporary_beside(dest: &Path) -> std::io::Result<(std::fs::File, std::path::PathBuf)> {
    use std::os::unix::fs::MetadataExt;
    static COUNTER: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let dir = dest.parent().unwrap_or(Path::new(""));
    let (f, temp) = loop {
        let n = COUNTER.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let temp = dir.join(format!(".cpnav-{}-{n}.mcap.tmp", std::process::id()));
        match std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&temp)
        {
            Ok(f) => break (f, temp),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(e),
        }
    };
    if let Ok(old) = std::fs::metadata(dest) {
        // a failure here leaves the temporary file's own (the creator's) mode and owner
        let _ = f.set_permissions(old.permissions());
        let _ = std::os::unix::fs::fchown(&f, Some(old.uid()), Some(old.gid()));
    }
    Ok((f, temp))
}

/// `path` with every symbolic link at its end followed, also to a target that does not exist
/// yet (a log written through a link lands at its target, as `File::create` writes).
///
/// # Errors
/// A loop of links (more than 40), or a link that cannot be read.
pub fn follow_links(path: &Path) -> std::io::Result<std::path::PathBuf> {
    let mut p = path.to_path_buf();
    for _ in 0..40 {
        match std::fs::symlink_metadata(&p) {
            Ok(m) if m.file_type().is_symlink() => {
                let target = std::fs::read_link(&p)?;
                p = match p.parent() {
                    Some(dir) if target.is_relative() => dir.join(target),
                    _ => target,
                };
            }
            _ => return Ok(p),
        }
    }
    Err(std::io::Error::new(
        std::io::ErrorKind::InvalidInput,
        "too many levels of symbolic links",
    ))
}

fn mcap_err(file: &str) -> impl Fn(mcap::McapError) -> VizError + '_ {
    move |e| VizError::Mcap {
        file: file.to_string(),
        message: e.to_string(),
    }
}

impl McapLog<BufWriter<std::fs::File>> {
    /// Starts the log of the file at `path`. It is written to a hidden temporary file beside
    /// it, which [`McapLog::finish`] renames to `path` (replacing an earlier file there with
    /// its permissions and, where allowed, owner; through a symbolic link, the file it points
    /// to; a hard link to the earlier file keeps the earlier log); a log dropped unfinished is
    /// removed. Where the user may not create a file beside it (a folder they may not write
    /// to), the log is written to `path` in place, not in one step.
    ///
    /// # Errors
    /// [`VizError::Io`] if the file cannot be created, [`VizError::Mcap`] if the header cannot
    /// be written.
    pub fn create(path: impl AsRef<Path>) -> Result<Self, VizError> {
        let path = path.as_ref();
        let file = path.display().to_string();
        let io = |source| VizError::Io {
            file: file.clone(),
            source,
        };
        let dest = follow_links(path).map_err(io)?;
        let (f, temp) = match temporary_beside(&dest) {
            Ok(made) => made,
            // a folder the user may not write to, but a log there they may: in place (not
            // in one step: a run that fails while writing leaves a partial log)
            Err(e) if e.kind() == std::io::ErrorKind::PermissionDenied => {
                let f = std::fs::File::create(&dest).map_err(io)?;
                return Self::new(BufWriter::new(f), file);
            }
            Err(e) => return Err(io(e)),
        };
        let replace = Replace {
            temp,
            dest,
            done: false,
        };
        let mut log = Self::new(BufWriter::new(f), file)?;
        log.replace = Some(replace);
        Ok(log)
    }
}

impl<W: Write + Seek> McapLog<W> {
    /// Starts a log on `w`; `label` names it in errors.
    ///
    /// # Errors
    /// [`VizError::Mcap`] if the header cannot be written.
    pub fn new(w: W, label: impl Into<String>) -> Result<Self, VizError> {
        let file = label.into();
        let writer = mcap::WriteOptions::new()
            .compression(None)
            .profile("")
            .library(concat!("cpnav-viz ", env!("CARGO_PKG_VERSION")))
            .create(w)
            .map_err(mcap_err(&file))?;
        Ok(Self {
            writer,
            file,
            sequence: 0,
            schemas: BTreeMap::new(),
            replace: None,
        })
    }

    /// Adds a channel `topic` of JSON messages with the JSON schema `schema` named `name`.
    ///
    /// # Errors
    /// [`VizError::Mcap`] from the writer.
    pub fn channel(
        &mut self,
        topic: &str,
        name: &str,
        schema: &Value,
    ) -> Result<Channel, VizError> {
        let id = match self.schemas.get(name) {
            Some(&id) => id,
            None => {
                let text = schema.to_string();
                let id = self
                    .writer
                    .add_schema(name, "jsonschema", text.as_bytes())
                    .map_err(mcap_err(&self.file))?;
                self.schemas.insert(name.to_string(), id);
                id
            }
        };
        let channel = self
            .writer
            .add_channel(id, topic, "json", &BTreeMap::new())
            .map_err(mcap_err(&self.file))?;
        Ok(Channel(channel))
    }

    /// Adds a `foxglove.SceneUpdate` channel.
    ///
    /// # Errors
    /// [`VizError::Mcap`] from the writer.
    pub fn scene_channel(&mut self, topic: &str) -> Result<Channel, VizError> {
        self.channel(topic, schema::SCENE_UPDATE, &schema::scene_update())
    }

    /// Writes `message` on `channel` at `log_time` (ns).
    ///
    /// # Errors
    /// [`VizError::Mcap`] from the writer.
    pub fn write(
        &mut self,
        channel: Channel,
        log_time: u64,
        message: &Value,
    ) -> Result<(), VizError> {
        let data = message.to_string();
        self.sequence = self.sequence.wrapping_add(1);
        self.writer
            .write_to_known_channel(
                &mcap::records::MessageHeader {
                    channel_id: channel.0,
                    sequence: self.sequence,
                    log_time,
                    publish_time: log_time,
                },
                data.as_bytes(),
            )
            .map_err(mcap_err(&self.file))
    }

    /// Writes the summary and closes the log (a [`McapLog::create`] log then takes its
    /// path).
    ///
    /// # Errors
    /// [`VizError::Mcap`] from the writer, [`VizError::Io`] if the stream cannot be flushed
    /// or the file renamed.
    pub fn finish(self) -> Result<(), VizError> {
        let McapLog {
            mut writer,
            file,
            replace,
            ..
        } = self;
        writer.finish().map_err(mcap_err(&file))?;
        let io = |source| VizError::Io {
            file: file.clone(),
            source,
        };
        let mut stream = writer.into_inner();
        stream.flush().map_err(io)?;
        drop(stream);
        if let Some(mut r) = replace {
            // a path that cannot be renamed over (a bind-mounted file, another user's file
            // in a sticky folder) is written in place, once it has been opened for writing
            // (`fs::copy` truncated it first and then failed to change its mode); the log is
            // read back and its temporary file removed first, so that a full disk needs room
            // for one copy of it, not two
            if std::fs::rename(&r.temp, &r.dest).is_err() {
                let mut target = std::fs::OpenOptions::new()
                    .write(true)
                    .open(&r.dest)
                    .map_err(io)?;
                let bytes = std::fs::read(&r.temp).map_err(io)?;
                std::fs::remove_file(&r.temp).map_err(io)?;
                r.done = true;
                target.set_len(0).map_err(io)?;
                target.write_all(&bytes).map_err(io)?;
            } else {
                r.done = true;
            }
        }
        Ok(())
    }
}

/// The largest MCAP file [`read_channels`] reads (it reads the file whole): 4 GiB, far above
/// any log cpnav writes (a 300-step crowd run is about 3 MB).
pub const MAX_READ_BYTES: u64 = 4 << 30;

/// One channel of an MCAP file as read back.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ChannelSummary {
    /// The topic.
    pub topic: String,
    /// The schema's name (`foxglove.SceneUpdate`, ...), empty without a schema.
    pub schema: String,
    /// The schema's encoding (`jsonschema`).
    pub schema_encoding: String,
    /// The message encoding (`json`).
    pub message_encoding: String,
    /// Messages on the channel.
    pub messages: usize,
    /// The first and last log time (ns).
    pub log_time_range: (u64, u64),
}

/// One channel of an MCAP file with the log time of every message on it, in file order.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ChannelLog {
    /// The topic.
    pub topic: String,
    /// The schema's name (`foxglove.SceneUpdate`, ...), empty without a schema.
    pub schema: String,
    /// The schema's encoding (`jsonschema`), empty without a schema.
    pub schema_encoding: String,
    /// The message encoding (`json`).
    pub message_encoding: String,
    /// The log time (ns) of each message, in file order.
    pub log_times: Vec<u64>,
}

/// What [`read_channels`] found in a file.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct McapContents {
    /// The channels, in topic order (channels sharing a topic in the order of their ids),
    /// with those the summary lists that carry no message.
    pub channels: Vec<ChannelLog>,
    /// Whether the file has a summary section with statistics (every file cpnav writes has
    /// one); its message count, channel count and per-channel message counts were checked
    /// against the messages read.
    pub has_summary: bool,
}

/// Reads every message of an MCAP file: per channel, its schema, encodings and log times.
/// A JSON message must parse to a JSON object, and where the file has a summary section its
/// statistics must agree with what was read (messages and channels).
///
/// # Example
/// ```
/// # use cpnav_viz::mcap::{Clock, McapLog, read_channels};
/// # let dir = tempfile::tempdir()?;
/// let file = dir.path().join("log.mcap");
/// let mut log = McapLog::create(&file)?;
/// let metrics = log.channel("/metrics", "my.Metrics", &serde_json::json!({"type": "object"}))?;
/// for t in 0..3 {
///     log.write(metrics, Clock::seconds_per_step(0.5).at(t), &serde_json::json!({"t": t}))?;
/// }
/// log.finish()?;
/// let read = read_channels(&file)?;
/// assert!(read.has_summary);
/// assert_eq!(read.channels[0].log_times, [0, 500_000_000, 1_000_000_000]);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
///
/// # Errors
/// [`VizError::Io`] if the file cannot be read, [`VizError::Mcap`] if it is not a valid MCAP
/// file, a JSON message is not a JSON object, or the summary disagrees with the messages.
pub fn read_channels(path: impl AsRef<Path>) -> Result<McapContents, VizError> {
    read_channels_within(path.as_ref(), MAX_READ_BYTES)
}

/// [`read_channels`] of a file of at most `max` bytes.
fn read_channels_within(path: &Path, max: u64) -> Result<McapContents, VizError> {
    let file = path.display().to_string();
    // the file is read whole (`/dev/zero` or a stray huge file would grow without bound)
    let bytes = cpnav_conformal::input::read_bounded(path, max).map_err(|source| VizError::Io {
        file: file.clone(),
        source,
    })?;
    let bad = |message: String| VizError::Mcap {
        file: file.clone(),
        message,
    };
    let log_of = |c: &mcap::Channel<'_>| ChannelLog {
        topic: c.topic.clone(),
        schema: c.schema.as_ref().map_or(String::new(), |s| s.name.clone()),
        schema_encoding: c
            .schema
            .as_ref()
            .map_or(String::new(), |s| s.encoding.clone()),
        message_encoding: c.message_encoding.clone(),
        log_times: Vec::new(),
    };
    // keyed by channel id: two channels may share a topic
    let mut by_id: BTreeMap<u16, ChannelLog> = BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).map_err(mcap_err(&file))? {
        let m = m.map_err(mcap_err(&file))?;
        if m.channel.message_encoding == "json" {
            let v = serde_json::from_slice::<Value>(&m.data)
                .map_err(|e| bad(format!("{}: message {}: {e}", m.channel.topic, m.sequence)))?;
            if !v.is_object() {
                return Err(bad(format!(
                    "{}: message {}: not a JSON object",
                    m.channel.topic, m.sequence
                )));
            }
        }
        by_id
            .entry(m.channel.id)
            .or_insert_with(|| log_of(&m.channel))
            .log_times
            .push(m.log_time);
    }
    let summary = mcap::Summary::read(&bytes).map_err(mcap_err(&file))?;
    if let Some(summary) = &summary {
        // channels declared without a message
        for (id, c) in &summary.channels {
            by_id.entry(*id).or_insert_with(|| log_of(c));
        }
    }
    let stats = summary.as_ref().and_then(|s| s.stats.as_ref());
    if let Some(stats) = stats {
        let read: usize = by_id.values().map(|c| c.log_times.len()).sum();
        if stats.message_count != read as u64 {
            return Err(bad(format!(
                "the summary counts {} messages, the file holds {read}",
                stats.message_count
            )));
        }
        if u64::from(stats.channel_count) != by_id.len() as u64 {
            return Err(bad(format!(
                "the summary counts {} channels, the file declares {}",
                stats.channel_count,
                by_id.len()
            )));
        }
        for (id, &n) in &stats.channel_message_counts {
            let held = by_id.get(id).map_or(0, |c| c.log_times.len());
            if n != held as u64 {
                return Err(bad(format!(
                    "the summary counts {n} messages on channel {id}, the file holds {held}"
                )));
            }
        }
    }
    let mut channels: Vec<(u16, ChannelLog)> = by_id.into_iter().collect();
    channels.sort_by(|(i, a), (j, b)| a.topic.cmp(&b.topic).then(i.cmp(j)));
    Ok(McapContents {
        channels: channels.into_iter().map(|(_, c)| c).collect(),
        has_summary: stats.is_some(),
    })
}

/// Reads an MCAP file and lists its channels in topic order with their message counts and
/// log-time ranges ([`read_channels`], condensed).
///
/// # Errors
/// As [`read_channels`].
pub fn summarize(path: impl AsRef<Path>) -> Result<Vec<ChannelSummary>, VizError> {
    Ok(read_channels(path)?
        .channels
        .into_iter()
        .map(|c| ChannelSummary {
            messages: c.log_times.len(),
            log_time_range: (
                c.log_times.iter().copied().min().unwrap_or(0),
                c.log_times.iter().copied().max().unwrap_or(0),
            ),
            topic: c.topic,
            schema: c.schema,
            schema_encoding: c.schema_encoding,
            message_encoding: c.message_encoding,
        })
        .collect())
}

const FRAME: &str = "map";

/// Writes a grid plan (`cpnav plan --mcap`): `/map` (blocked cells as cubes, the goal),
/// `/obstacles` (each predicted disc and its conformal discs at every confidence level of the
/// problem whose radius is finite), `/robot`, `/path` (the plan and the trail so far) and `/metrics` (per step:
/// confidence, level, clearance, the union bound so far, the conformal radius of the lowest
/// level) at every step `t = 0..=k`.
///
/// # Errors
/// [`VizError::Empty`] for an empty plan, [`VizError::Io`] or [`VizError::Mcap`] on writing.
pub fn write_grid_plan(
    problem: &Problem,
    report: &PathReport,
    clock: Clock,
    path: impl AsRef<Path>,
) -> Result<(), VizError> {
    if report.steps.is_empty() {
        return Err(VizError::Empty("a grid plan with no step".into()));
    }
    let mut log = McapLog::create(path)?;
    let map = log.scene_channel("/map")?;
    let obstacles = log.scene_channel("/obstacles")?;
    let robot = log.scene_channel("/robot")?;
    let trail = log.scene_channel("/path")?;
    let fields = [
        "confidence",
        "level",
        "clearance",
        "union_bound",
        "radius_lowest_level",
    ];
    let metrics = log.channel(
        "/metrics",
        "cpnav.PlanMetrics",
        &schema::metrics(
            "cpnav.PlanMetrics",
            "One step of a grid plan: c(s_t, t), its level, d(s_t, t), min(1, sum_{j<=t} (1 - c_j)), and the conformal radius of the lowest level at t",
            &fields,
        ),
    )?;
    let grid = &problem.grid;
    // the map: blocked cells, merged into horizontal runs
    let mut scene = SceneBuilder::new(0, FRAME, "map");
    for y in 0..grid.height() {
        let mut x = 0;
        while x < grid.width() {
            if grid.is_passable(x as i64, y as i64) {
                x += 1;
                continue;
            }
            let start = x;
            while x < grid.width() && !grid.is_passable(x as i64, y as i64) {
                x += 1;
            }
            let len = (x - start) as f64;
            scene.cube(
                [start as f64 - 0.5 + len / 2.0, y as f64, 0.5],
                [len, 1.0, 1.0],
                Rgba(0.2, 0.2, 0.2, 1.0),
            );
        }
    }
    border(
        &mut scene,
        [-0.5, -0.5],
        [grid.width() as f64 - 0.5, grid.height() as f64 - 0.5],
    );
    goal_disc(
        &mut scene,
        [problem.goal.0 as f64, problem.goal.1 as f64],
        0.5,
        0.8,
    );
    log.write(map, 0, &scene.update())?;

    let levels = problem.levels.as_slice();
    let plan_points: Vec<[f64; 2]> = report
        .steps
        .iter()
        .map(|s| [s.x as f64, s.y as f64])
        .collect();
    let mut union = 0.0_f64;
    for (t, step) in report.steps.iter().enumerate() {
        let time = clock.at(t as i64);
        let mut obs = SceneBuilder::new(time, FRAME, "obstacles");
        let mut discs = SceneBuilder::new(time, FRAME, "conformal-discs");
        for o in &problem.obstacles {
            let p = o.position(t);
            obs.cylinder(p, o.radius, 0.6, Rgba(0.6, 0.0, 0.0, 1.0));
            for (l, &level) in levels.iter().enumerate() {
                // An unbounded level covers the plane: no disc stands for it (its radius is
                // null in `/metrics` when it is the lowest level).
                let Some(r) = problem
                    .scores
                    .radius(t.max(1), level, problem.form)
                    .finite()
                else {
                    continue;
                };
                let alpha = 0.12 + 0.08 * l as f64;
                discs.cylinder(
                    p,
                    o.radius + r + problem.robot_radius,
                    0.05,
                    Rgba(0.94, 0.47, 0.47, alpha),
                );
            }
        }
        log.write(obstacles, time, &SceneBuilder::merge(&[obs, discs]))?;
        let mut r = SceneBuilder::new(time, FRAME, "robot");
        r.cylinder(
            plan_points[t],
            problem.robot_radius.max(0.35),
            0.8,
            Rgba(0.0, 0.45, 0.7, 1.0),
        );
        log.write(robot, time, &r.update())?;
        let mut p = SceneBuilder::new(time, FRAME, "plan");
        p.line_strip(&plan_points, 0.06, Rgba(0.0, 0.45, 0.7, 0.35));
        p.line_strip(&plan_points[..=t], 0.12, Rgba(0.0, 0.45, 0.7, 1.0));
        log.write(trail, time, &p.update())?;
        if t >= 1 {
            union += 1.0 - step.confidence;
        }
        let lowest = levels.last().copied().unwrap_or(0.0);
        let radius_lowest = problem
            .scores
            .radius(t.max(1), lowest, problem.form)
            .finite();
        log.write(
            metrics,
            time,
            &json!({
                "timestamp": scene::time(time),
                "t": t,
                "confidence": step.confidence,
                "level": step.level,
                "clearance": finite(step.clearance),
                "union_bound": union.min(1.0),
                "radius_lowest_level": radius_lowest,
            }),
        )?;
    }
    log.finish()
}

fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

/// The rectangle `[min, max]` as a thin black loop: a map's border.
fn border(scene: &mut SceneBuilder, min: [f64; 2], max: [f64; 2]) {
    scene.line_loop(
        &[
            [min[0], min[1]],
            [max[0], min[1]],
            [max[0], max[1]],
            [min[0], max[1]],
        ],
        0.05,
        Rgba(0.0, 0.0, 0.0, 1.0),
    );
}

/// The goal region: a flat green disc of `radius` at `centre` (opacity `alpha`), labelled.
fn goal_disc(scene: &mut SceneBuilder, centre: [f64; 2], radius: f64, alpha: f64) {
    scene.cylinder(centre, radius, 0.02, Rgba(0.0, 0.62, 0.45, alpha));
    scene.text([centre[0], centre[1], 1.0], "goal");
}

/// Horizons whose conformal discs the closed-loop log draws: every 5th and the last.
fn drawn_horizons(h: usize) -> Vec<usize> {
    let mut ks: Vec<usize> = (5..=h).step_by(5).collect();
    if h > 0 && ks.last() != Some(&h) {
        ks.push(h);
    }
    ks
}

/// Writes a closed-loop run (`cpnav rrt --mcap`): `/map` (bounds, static obstacles, goal),
/// `/obstacles` (the true obstacles), `/robot`, `/path` (the planned path and the executed
/// trail) and `/metrics` (next-step and average node confidence, the scheduled confidence, the
/// radii of horizons 1 and `H`, ACP's `lambda`, the mode, the clearance) at every step; with
/// snapshots in the report also `/predictions` (predicted centres and their conformal discs)
/// and `/tree` (every edge of the step's tree).
///
/// # Errors
/// [`VizError::Empty`] for a run with no step, [`VizError::Io`] or [`VizError::Mcap`] on
/// writing.
pub fn write_closed_loop(
    scenario: &Scenario,
    report: &RunReport,
    clock: Clock,
    path: impl AsRef<Path>,
) -> Result<(), VizError> {
    if report.log.is_empty() {
        return Err(VizError::Empty("a closed-loop run with no step".into()));
    }
    let mut log = McapLog::create(path)?;
    let map = log.scene_channel("/map")?;
    let obstacles = log.scene_channel("/obstacles")?;
    let with_snapshots = !report.snapshots.is_empty();
    let (predictions, tree) = if with_snapshots {
        (
            Some(log.scene_channel("/predictions")?),
            Some(log.scene_channel("/tree")?),
        )
    } else {
        (None, None)
    };
    let robot = log.scene_channel("/robot")?;
    let trail = log.scene_channel("/path")?;
    let fields = [
        "next_step_confidence",
        "avg_node_confidence",
        "scheduled_next_confidence",
        "radius_h1",
        "radius_last",
        "lambda",
        "adaptive",
        "clearance",
        "collision",
    ];
    let metrics = log.channel(
        "/metrics",
        "cpnav.ClosedLoopMetrics",
        &schema::metrics(
            "cpnav.ClosedLoopMetrics",
            "One closed-loop step: confidences, the conformal radii planned with at horizons 1 and H, ACP's lambda (horizon 1), the mode (1 adaptive), the clearance to the true obstacles and whether the step collided",
            &fields,
        ),
    )?;
    // the map
    let b = *scenario.world.bounds();
    let mut scene = SceneBuilder::new(0, FRAME, "map");
    border(&mut scene, b.min, b.max);
    for s in scenario.world.statics() {
        match &s.spec {
            StaticShape::Disc { center, radius } => {
                scene.cylinder(*center, *radius, 1.0, Rgba(0.47, 0.47, 0.47, 1.0));
            }
            StaticShape::Box {
                center,
                half_extents,
                angle,
            } => scene.rotated_cube(
                [center[0], center[1], 0.5],
                [2.0 * half_extents[0], 2.0 * half_extents[1], 1.0],
                *angle,
                Rgba(0.47, 0.47, 0.47, 1.0),
            ),
            StaticShape::Polygon { points } => {
                scene.polygon(points, Rgba(0.47, 0.47, 0.47, 1.0));
            }
        }
    }
    goal_disc(&mut scene, scenario.goal.center, scenario.goal.radius, 0.6);
    log.write(map, 0, &scene.update())?;

    let robot_radius = scenario.robot.footprint.bounding_radius();
    let executed: Vec<[f64; 2]> = report.log.iter().map(|s| s.position).collect();
    for (i, step) in report.log.iter().enumerate() {
        let time = clock.at(step.t);
        let mut obs = SceneBuilder::new(time, FRAME, "obstacles");
        for (o, p) in step.obstacles.iter().enumerate() {
            let r = scenario.obstacles.get(o).map_or(0.3, |m| m.radius);
            let colour = if step.collision {
                Rgba(1.0, 0.0, 0.0, 1.0)
            } else {
                Rgba(0.55, 0.0, 0.0, 1.0)
            };
            obs.cylinder(*p, r, 0.6, colour);
        }
        log.write(obstacles, time, &obs.update())?;
        let snap = report.snapshots.get(i);
        if let (Some(channel), Some(snap)) = (predictions, snap) {
            let mut pred = SceneBuilder::new(time, FRAME, "predictions");
            for (o, centres) in snap.predicted.iter().enumerate() {
                let own = snap.obstacle_radii.get(o).copied().unwrap_or(0.0);
                pred.line_strip(centres, 0.03, Rgba(0.55, 0.0, 0.0, 0.8));
                for k in drawn_horizons(snap.radii.len()) {
                    let r = own + snap.radii[k - 1];
                    if let (Some(&c), true) = (centres.get(k), r.is_finite()) {
                        pred.cylinder(c, r, 0.02, Rgba(0.94, 0.47, 0.47, 0.15));
                    }
                }
            }
            log.write(channel, time, &pred.update())?;
        }
        if let (Some(channel), Some(snap)) = (tree, snap) {
            let mut edges = Vec::with_capacity(2 * snap.nodes.len());
            for n in &snap.nodes {
                if let Some(q) = n.parent.and_then(|p| snap.nodes.get(p)) {
                    edges.push([q.x[0], q.x[1], q.t]);
                    edges.push([n.x[0], n.x[1], n.t]);
                }
            }
            let mut t = SceneBuilder::new(time, FRAME, "tree");
            t.line_list(&edges, 0.02, Rgba(0.47, 0.63, 0.86, 0.6));
            log.write(channel, time, &t.update())?;
        }
        let mut r = SceneBuilder::new(time, FRAME, "robot");
        r.cylinder(step.position, robot_radius, 0.8, Rgba(0.0, 0.45, 0.7, 1.0));
        log.write(robot, time, &r.update())?;
        let mut p = SceneBuilder::new(time, FRAME, "path");
        if let Some(snap) = snap {
            let planned: Vec<[f64; 2]> = snap
                .path
                .iter()
                .filter_map(|&j| snap.nodes.get(j))
                .map(|n| n.x)
                .collect();
            p.line_strip(&planned, 0.08, Rgba(0.0, 0.62, 0.45, 1.0));
        }
        p.line_strip(&executed[..=i], 0.05, Rgba(0.0, 0.39, 0.0, 1.0));
        log.write(trail, time, &p.update())?;
        log.write(
            metrics,
            time,
            &json!({
                "timestamp": scene::time(time),
                "t": step.t,
                "next_step_confidence": step.next_step_confidence,
                "avg_node_confidence": step.avg_node_confidence,
                "scheduled_next_confidence": step.scheduled_next_confidence,
                "radius_h1": step.radii.first().copied().and_then(finite),
                "radius_last": step.radii.last().copied().and_then(finite),
                "lambda": step.lambda,
                "adaptive": u8::from(matches!(step.mode, cpnav_sampling::CpMode::Adaptive)),
                "clearance": finite(step.clearance),
                "collision": u8::from(step.collision),
            }),
        )?;
    }
    log.finish()
}

#[cfg(test)]
mod tests {
    #[test]
    fn an_endless_file_is_refused_at_the_read_cap() {
        // /dev/zero grew the read without bound; a small cap shows the refusal quickly
        let e = super::read_channels_within(std::path::Path::new("/dev/zero"), 1 << 20)
            .expect_err("past the cap");
        match e {
            crate::VizError::Io { source, .. } => {
                assert_eq!(source.kind(), std::io::ErrorKind::InvalidData);
            }
            other => panic!("{other}"),
        }
    }
}
