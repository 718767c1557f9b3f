//! Debug images of the light maps (any MIP level): what the sun sees, and
//! where the first-entry/last-exit assumption breaks (paper figure 12a).
//!
//! Image row 0 is the map's *last* row, so light-space +y points up in the
//! image and +x to the right. Empty texels (coverage below
//! [`MIN_COVERAGE`](super::MIN_COVERAGE)) are dark blue `(0, 0, 64)`.

use super::maps::LightMaps;
use std::path::Path;

/// Which map to draw.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DebugMap {
    /// Filtered Zmin, grey from the nearest (black) to the farthest (white) covered value.
    ZMin,
    /// Filtered Zmax, same scale as `ZMin`.
    ZMax,
    /// `Zmax − Zmin`, grey from 0 (black) to the largest (white).
    Thickness,
    /// The normal in the light frame, `(n·x, n·y, −n·z)·½ + ½` as RGB (a
    /// surface facing the sun is blue-ish).
    Normal,
    /// Coverage A, grey.
    Coverage,
    /// Mean crossings: ≤ 2 grey (convex), up to 4 orange, above 4 red.
    Crossings,
}

impl DebugMap {
    /// Every map, in the order the CLI writes them.
    pub const ALL: [DebugMap; 6] = [
        DebugMap::ZMin,
        DebugMap::ZMax,
        DebugMap::Thickness,
        DebugMap::Normal,
        DebugMap::Coverage,
        DebugMap::Crossings,
    ];

    /// File-name stem: `zmin`, `zmax`, `thickness`, `normal`, `coverage`, `crossings`.
    pub fn name(self) -> &'static str {
        match self {
            DebugMap::ZMin => "zmin",
            DebugMap::ZMax => "zmax",
            DebugMap::Thickness => "thickness",
            DebugMap::Normal => "normal",
            DebugMap::Coverage => "coverage",
            DebugMap::Crossings => "crossings",
        }
    }
}

const EMPTY: [u8; 3] = [0, 0, 64];

fn grey(v: f32) -> [u8; 3] {
    let g = (v.clamp(0.0, 1.0) * 255.0).round() as u8;
    [g, g, g]
}

/// The RGB8 pixels (`width × height × 3`, image row 0 = map row
/// `height − 1`) of map `which` at MIP `level` (clamped to the last level).
pub fn debug_rgb(maps: &LightMaps, which: DebugMap, level: usize) -> (usize, usize, Vec<u8>) {
    let level = level.min(maps.pyramid().len() - 1);
    let lv = maps.pyramid().level(level);
    let (w, h) = (lv.width, lv.height);
    let samples: Vec<_> = lv.texels.iter().map(|t| maps.resolve(t)).collect();
    let covered = || samples.iter().filter(|s| s.covered());
    let (lo, hi) = covered().fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), s| {
        (lo.min(s.z_min), hi.max(s.z_max))
    });
    let t_max = covered().fold(0.0f32, |m, s| m.max(s.thickness()));
    let span = (hi - lo).max(f32::MIN_POSITIVE);
    let f = maps.frame();
    let mut rgb = Vec::with_capacity(w * h * 3);
    for row in (0..h).rev() {
        for s in &samples[row * w..(row + 1) * w] {
            let px = if which == DebugMap::Coverage {
                grey(s.coverage)
            } else if !s.covered() {
                EMPTY
            } else {
                match which {
                    DebugMap::ZMin => grey((s.z_min - lo) / span),
                    DebugMap::ZMax => grey((s.z_max - lo) / span),
                    DebugMap::Thickness => grey(s.thickness() / t_max.max(f32::MIN_POSITIVE)),
                    DebugMap::Normal => {
                        let c = |v: f32| ((v * 0.5 + 0.5).clamp(0.0, 1.0) * 255.0).round() as u8;
                        [
                            c(s.normal.dot(f.x_axis)),
                            c(s.normal.dot(f.y_axis)),
                            c(-s.normal.dot(f.z_axis)),
                        ]
                    }
                    DebugMap::Crossings => {
                        if s.crossings <= 2.01 {
                            [160, 160, 160]
                        } else if s.crossings <= 4.0 {
                            [255, 140, 0]
                        } else {
                            [220, 20, 20]
                        }
                    }
                    DebugMap::Coverage => grey(s.coverage),
                }
            };
            rgb.extend_from_slice(&px);
        }
    }
    (w, h, rgb)
}

/// Writes [`debug_rgb`] as a PNG at `path`, atomically.
pub fn write_debug_png(
    maps: &LightMaps,
    which: DebugMap,
    level: usize,
    path: impl AsRef<Path>,
) -> crate::Result<()> {
    use crate::Error;
    let path = path.as_ref();
    let (w, h, rgb) = debug_rgb(maps, which, level);
    let img = image::RgbImage::from_raw(w as u32, h as u32, rgb)
        .ok_or_else(|| Error::arg("debug image", "buffer size mismatch", ""))?;
    let mut bytes = Vec::new();
    img.write_to(
        &mut std::io::Cursor::new(&mut bytes),
        image::ImageFormat::Png,
    )
    .map_err(|e| Error::arg("png encoding", e.to_string(), ""))?;
    crate::atomic::write_bytes_atomic(path, &bytes)
}
