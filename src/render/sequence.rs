//! Animations: a frame range rendered frame by frame, the way the paper
//! animates its clouds (§9: geometry, distance field and light maps rebuilt
//! per frame), split into shards for a cluster job array.
//!
//! Conventions:
//! * Frames are integers; a range `A..B` is **inclusive** (`1..24` is 24
//!   frames, as in animation packages). The scene's time of frame `k` is
//!   `t = k / fps` seconds, computed in f64 and rounded to f32
//!   ([`frame_time`]).
//! * Shard `i/N` (0 ≤ i < N, as `cloudref precompute --shard`) renders the
//!   frames whose position `k − A` in the range satisfies `(k − A) mod N = i`
//!   (round robin, so neighbouring frames — which cost about the same — are
//!   spread over the tasks). The N shards cover every frame exactly once.
//! * Output files are numbered `<stem>.<frame, 4 digits>.<ext>`:
//!   `out.png` → `out.0001.png`, `renders/c.exr` → `renders/c.0012.exr`
//!   (more digits from frame 10 000 on; no extension: `out.0001`).
//! * The assets (transport model, phase texture) are loaded once; a frame of
//!   a sequence is bit-identical to the same frame rendered alone with
//!   `--time k/fps` (tested in `tests/render_sequence.rs`).

use std::path::{Path, PathBuf};

use crate::geometry::CloudGeometry;
use crate::scene::Scene;
pub use crate::transport::precompute::Shard;
use crate::{Error, Result};

use super::{render_cloud, Assets, RenderOutput, RenderSettings};

/// Default frames per second of `--frames`.
pub const DEFAULT_FPS: f32 = 24.0;

/// An inclusive range of frame numbers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FrameRange {
    /// First frame rendered.
    pub first: u32,
    /// Last frame rendered (≥ `first`).
    pub last: u32,
}

impl FrameRange {
    /// Parses `A..B` (inclusive, 0 ≤ A ≤ B) or a single frame `A`.
    pub fn parse(s: &str) -> Result<FrameRange> {
        let fix = "write --frames A..B with 0 ≤ A ≤ B (inclusive), e.g. --frames 1..48";
        let num = |t: &str| -> Result<u32> {
            t.trim().parse::<u32>().map_err(|_| {
                Error::arg(
                    "--frames",
                    format!("'{t}' is not a non-negative integer"),
                    fix,
                )
            })
        };
        let (first, last) = match s.split_once("..") {
            Some((a, b)) => (num(a)?, num(b.strip_prefix('=').unwrap_or(b))?),
            None => {
                let a = num(s)?;
                (a, a)
            }
        };
        if last < first {
            return Err(Error::arg(
                "--frames",
                format!("{first}..{last} is empty (B < A)"),
                fix,
            ));
        }
        Ok(FrameRange { first, last })
    }

    /// Number of frames.
    pub fn len(&self) -> u64 {
        (self.last - self.first) as u64 + 1
    }

    /// Always false (a range holds at least one frame).
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The frames of shard `shard`, ascending (module docs): position
    /// `k − first` modulo `shard.count` equals `shard.index`.
    pub fn shard(&self, shard: Shard) -> Vec<u32> {
        let n = shard.count.max(1) as u64;
        (self.first..=self.last)
            .filter(|k| (*k - self.first) as u64 % n == shard.index as u64)
            .collect()
    }
}

/// The scene time of frame `frame` at `fps` frames per second, `frame / fps`
/// (in f64, rounded to f32).
pub fn frame_time(frame: u32, fps: f32) -> f32 {
    (frame as f64 / fps as f64) as f32
}

/// Checks a frame rate (finite, > 0).
pub fn check_fps(fps: f32) -> Result<f32> {
    if fps.is_finite() && fps > 0.0 {
        Ok(fps)
    } else {
        Err(Error::arg(
            "--fps",
            format!("{fps} is not a positive frame rate"),
            "use e.g. --fps 24",
        ))
    }
}

/// The numbered file of `frame` for the output `path` (module docs):
/// `out.png` → `out.0001.png`.
pub fn numbered_path(path: &Path, frame: u32) -> PathBuf {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let name = match path.extension() {
        Some(ext) => format!("{stem}.{frame:04}.{}", ext.to_string_lossy()),
        None => format!("{stem}.{frame:04}"),
    };
    path.with_file_name(name)
}

/// Renders `frames` (in the order given) of `scene` at `fps`: per frame, the
/// cloud is brought to `t = frame/fps` ([`CloudGeometry::update_time`]:
/// noise offset only for a static mesh, mesh + BVH + distance field for an
/// animated one), the light maps are rebuilt ([`render_cloud`]), and
/// `on_frame(frame, output)` receives the result (write it there). `assets`
/// are shared by every frame. `settings.time` is ignored.
pub fn render_sequence<F>(
    scene: &Scene,
    settings: &RenderSettings,
    assets: &Assets,
    frames: &[u32],
    fps: f32,
    mut on_frame: F,
) -> Result<()>
where
    F: FnMut(u32, RenderOutput) -> Result<()>,
{
    let fps = check_fps(fps)?;
    super::check_settings(scene, settings)?;
    let mut cloud: Option<CloudGeometry> = None;
    for &frame in frames {
        let time = frame_time(frame, fps);
        let t0 = std::time::Instant::now();
        let mut cache = crate::geometry::field_cache::CacheUse::Off;
        match &mut cloud {
            Some(c) => {
                c.update_time(scene, time)?;
                if !CloudGeometry::mesh_is_animated(scene) && c.hypertexture().is_some() {
                    cache = crate::geometry::field_cache::CacheUse::Reused;
                }
            }
            None => {
                let (c, used) =
                    CloudGeometry::build_at_cached(scene, time, settings.cache_dir.as_deref())?;
                cloud = Some(c);
                cache = used;
            }
        }
        let cloud_s = t0.elapsed().as_secs_f64();
        let c = cloud
            .as_ref()
            .ok_or_else(|| Error::arg("cloud", "not built", "report this bug"))?;
        let st = RenderSettings {
            time: Some(time),
            ..settings.clone()
        };
        let mut out = render_cloud(scene, &st, assets, c)?;
        out.stats.cloud_s = cloud_s;
        out.stats.cloud_cache = cache;
        on_frame(frame, out)?;
    }
    Ok(())
}
