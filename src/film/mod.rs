//! Image buffers with named layers (AOVs), and their files: multi-layer
//! OpenEXR (linear f32) and 8-bit sRGB PNG.
//!
//! # Layout
//! A [`Film`] is `width × height` pixels holding any number of [`Layer`]s.
//! A layer has a name (`""` for the main image, e.g. `"single"`,
//! `"group.2"`, `"iters"`) and an ordered list of channel names (`R, G, B,
//! A`, or `Y`, or `0..7`). Samples are f32, stored **planar**: one contiguous
//! plane per channel, row-major, `plane[y * width + x]`, origin at the top
//! left. Planes are what OpenEXR stores and what comparisons scan; a renderer
//! writes pixels through a [`LayerId`] (no name lookup, no allocation) or
//! renders into tile-sized buffers ([`Tile`], [`Film::render_tiles`]) that
//! are merged in a fixed order, so the result does not depend on threads.
//!
//! # Channel names in files
//! The OpenEXR convention (read by oiiotool, Blender, Nuke, tev): a channel's
//! full name is `layer.channel`, the layer being everything before the
//! **last** dot. The main layer ([`DEFAULT_LAYER`], the empty name) is
//! written with bare names `R, G, B, A`, which every tool shows as the
//! image. So layer `group.2` with channels `R, G, B` is written as
//! `group.2.R, group.2.G, group.2.B`.
//!
//! # Colour
//! EXR holds linear values, untouched. PNG holds 8-bit sRGB codes made from
//! an already tone-mapped, linear, display-referred buffer in [0, 1] by the
//! sRGB OETF ([`srgb_oetf`], IEC 61966-2-1). When a PNG is read, the default
//! is its stored code values divided by `2^bits − 1` ([`PngDomain::Code`]):
//! that is what a GPU port's 8-bit framebuffer holds, so two PNGs are
//! compared code for code; [`PngDomain::Linear`] decodes them instead.

mod exr_io;
mod png_io;

pub use exr_io::{read_exr, read_exr_layer, write_exr, write_exr_with, ExrCompression};
pub use png_io::{read_png, srgb_eotf, srgb_oetf, write_png_rgb8, write_png_srgb8, PngDomain};

use crate::{Error, Result};
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::path::Path;

/// The name of the main layer: written to files with bare channel names
/// (`R, G, B, A`), the image every viewer shows.
pub const DEFAULT_LAYER: &str = "";

/// The largest accepted image, in pixels (16k × 16k): bounds the memory a
/// malformed header or a typo in `--width` can request.
pub const MAX_PIXELS: usize = 1 << 28;

/// The conventional name of the layer holding the variance of the mean of
/// layer `layer`: `var` for the main layer, `<layer>.var` otherwise (e.g.
/// `group.2.var`). A Monte-Carlo writer that stores mean and variance in one
/// EXR uses it; `cloudref compare --var` looks for it first.
pub fn variance_layer_name(layer: &str) -> String {
    if layer.is_empty() {
        "var".to_string()
    } else {
        format!("{layer}.var")
    }
}

/// Pairs of layer names that stand for the same image: single scattering is
/// `single` in the renderer's EXR and `group.1` (order group 1) in a
/// reference's. [`Film::find_layer`] reads either under the other name (and
/// their variance layers, `single.var` / `group.1.var`, likewise).
pub const LAYER_ALIASES: &[(&str, &str)] = &[("single", "group.1")];

/// The other names of layer `name` by [`LAYER_ALIASES`] (empty if none).
pub fn layer_aliases(name: &str) -> Vec<String> {
    let mut v = Vec::new();
    for (a, b) in LAYER_ALIASES {
        for (x, y) in [(a, b), (b, a)] {
            if name == *x {
                v.push(y.to_string());
            } else if name.strip_suffix(".var") == Some(x) {
                v.push(format!("{y}.var"));
            }
        }
    }
    v
}

/// How a layer is referred to in messages: `"(default)"` for the main layer.
pub fn display_layer_name(name: &str) -> String {
    if name.is_empty() {
        "(default)".to_string()
    } else {
        format!("\"{name}\"")
    }
}

fn check_size(width: usize, height: usize, what: &str) -> Result<()> {
    if width == 0 || height == 0 || width.saturating_mul(height) > MAX_PIXELS {
        return Err(Error::arg(
            what,
            format!("image size {width}x{height} is out of range"),
            format!("use 1 ≤ width·height ≤ {MAX_PIXELS}"),
        ));
    }
    Ok(())
}

fn check_name(kind: &str, name: &str, allow_empty: bool) -> Result<()> {
    let bad = name.chars().any(|c| !c.is_ascii_graphic());
    if (!allow_empty && name.is_empty())
        || bad
        || name.starts_with('.')
        || name.ends_with('.')
        || name.len() > 200
    {
        return Err(Error::arg(
            kind,
            format!("{name:?} is not a valid name"),
            "use 1..200 printable ASCII characters without spaces, not starting or ending with '.'",
        ));
    }
    Ok(())
}

/// One named layer: `channels.len()` planes of `width × height` f32 samples.
#[derive(Clone, Debug, PartialEq)]
pub struct Layer {
    name: String,
    channels: Vec<String>,
    width: usize,
    height: usize,
    data: Vec<f32>,
}

impl Layer {
    /// A zero-filled layer. `name` may be [`DEFAULT_LAYER`]; channel names
    /// must be distinct, non-empty and contain no `.` (the layer separator).
    pub fn new(name: &str, channels: &[&str], width: usize, height: usize) -> Result<Layer> {
        check_size(width, height, "layer size")?;
        let n = channels.len() * width * height;
        Self::from_planes(name, channels, width, height, vec![0.0; n])
    }

    /// A layer from planar data: `data[c * width * height + y * width + x]`.
    pub fn from_planes(
        name: &str,
        channels: &[&str],
        width: usize,
        height: usize,
        data: Vec<f32>,
    ) -> Result<Layer> {
        check_size(width, height, "layer size")?;
        check_name("layer name", name, true)?;
        if channels.is_empty() {
            return Err(Error::arg(
                "layer channels",
                format!("layer {} has no channels", display_layer_name(name)),
                "give at least one channel name, e.g. R, G, B",
            ));
        }
        for (i, c) in channels.iter().enumerate() {
            check_name("channel name", c, false)?;
            if c.contains('.') {
                return Err(Error::arg(
                    "channel name",
                    format!("{c:?} contains '.', the layer separator"),
                    "put the dotted part in the layer name",
                ));
            }
            if channels[..i].contains(c) {
                return Err(Error::arg(
                    "channel name",
                    format!("{c:?} appears twice in layer {}", display_layer_name(name)),
                    "give each channel a distinct name",
                ));
            }
        }
        let expected = channels.len() * width * height;
        if data.len() != expected {
            return Err(Error::arg(
                "layer data",
                format!("{} samples given, {expected} expected", data.len()),
                "pass channels × width × height samples",
            ));
        }
        Ok(Layer {
            name: name.to_string(),
            channels: channels.iter().map(|c| c.to_string()).collect(),
            width,
            height,
            data,
        })
    }

    /// A layer from interleaved data: `data[(y * width + x) * channels + c]`.
    pub fn from_interleaved(
        name: &str,
        channels: &[&str],
        width: usize,
        height: usize,
        data: &[f32],
    ) -> Result<Layer> {
        let mut l = Layer::new(name, channels, width, height)?;
        let nc = channels.len();
        if data.len() != nc * width * height {
            return Err(Error::arg(
                "layer data",
                format!(
                    "{} samples given, {} expected",
                    data.len(),
                    nc * width * height
                ),
                "pass channels × width × height samples",
            ));
        }
        let n = width * height;
        for (c, plane) in l.data.chunks_exact_mut(n).enumerate() {
            for (i, v) in plane.iter_mut().enumerate() {
                *v = data[i * nc + c];
            }
        }
        Ok(l)
    }

    /// The layer name ([`DEFAULT_LAYER`] for the main image).
    pub fn name(&self) -> &str {
        &self.name
    }
    /// Channel names, in order.
    pub fn channels(&self) -> &[String] {
        &self.channels
    }
    /// Number of channels.
    pub fn channel_count(&self) -> usize {
        self.channels.len()
    }
    /// Width in pixels.
    pub fn width(&self) -> usize {
        self.width
    }
    /// Height in pixels.
    pub fn height(&self) -> usize {
        self.height
    }
    /// The index of channel `name`.
    pub fn channel_index(&self, name: &str) -> Option<usize> {
        self.channels.iter().position(|c| c == name)
    }
    /// The full file name of channel `c`: `layer.channel`, or the bare channel
    /// name for the main layer.
    pub fn full_channel_name(&self, c: usize) -> String {
        if self.name.is_empty() {
            self.channels[c].clone()
        } else {
            format!("{}.{}", self.name, self.channels[c])
        }
    }
    /// All samples, planar.
    pub fn data(&self) -> &[f32] {
        &self.data
    }
    /// All samples, planar, mutable.
    pub fn data_mut(&mut self) -> &mut [f32] {
        &mut self.data
    }
    /// The plane of channel `c` (row-major, `width × height`). Panics if
    /// `c >= channel_count()` (a programming error, not an input error).
    pub fn plane(&self, c: usize) -> &[f32] {
        let n = self.width * self.height;
        &self.data[c * n..(c + 1) * n]
    }
    /// The plane of channel `c`, mutable.
    pub fn plane_mut(&mut self, c: usize) -> &mut [f32] {
        let n = self.width * self.height;
        &mut self.data[c * n..(c + 1) * n]
    }
    /// Sample of channel `c` at (x, y).
    #[inline]
    pub fn get(&self, x: usize, y: usize, c: usize) -> f32 {
        self.data[(c * self.height + y) * self.width + x]
    }
    /// Sets the sample of channel `c` at (x, y).
    #[inline]
    pub fn set(&mut self, x: usize, y: usize, c: usize, v: f32) {
        self.data[(c * self.height + y) * self.width + x] = v;
    }
    /// Sets the first `values.len()` channels of pixel (x, y).
    #[inline]
    pub fn set_pixel(&mut self, x: usize, y: usize, values: &[f32]) {
        let n = self.width * self.height;
        let i = y * self.width + x;
        for (c, &v) in values.iter().enumerate().take(self.channels.len()) {
            self.data[c * n + i] = v;
        }
    }
    /// Reads the first `out.len()` channels of pixel (x, y) into `out`.
    #[inline]
    pub fn pixel(&self, x: usize, y: usize, out: &mut [f32]) {
        let n = self.width * self.height;
        let i = y * self.width + x;
        for (c, o) in out.iter_mut().enumerate().take(self.channels.len()) {
            *o = self.data[c * n + i];
        }
    }
    /// The samples interleaved: `out[(y * width + x) * channels + c]`.
    pub fn to_interleaved(&self) -> Vec<f32> {
        let (n, nc) = (self.width * self.height, self.channels.len());
        let mut out = vec![0.0; n * nc];
        for c in 0..nc {
            for (i, &v) in self.plane(c).iter().enumerate() {
                out[i * nc + c] = v;
            }
        }
        out
    }
    /// A copy holding only `names`, in that order. `file` names the source in
    /// the error when a channel is missing.
    pub fn select(&self, names: &[&str], file: &Path) -> Result<Layer> {
        let mut data = Vec::with_capacity(names.len() * self.width * self.height);
        for n in names {
            let c = self.channel_index(n).ok_or_else(|| {
                Error::input(
                    file,
                    format!("layer {} channel {n:?}", display_layer_name(&self.name)),
                    format!(
                        "no such channel (the layer has {})",
                        self.channels.join(", ")
                    ),
                    "pick channels the layer has (--channels)",
                )
            })?;
            data.extend_from_slice(self.plane(c));
        }
        Layer::from_planes(&self.name, names, self.width, self.height, data)
    }
    /// The same samples under another layer name.
    pub fn renamed(mut self, name: &str) -> Result<Layer> {
        check_name("layer name", name, true)?;
        self.name = name.to_string();
        Ok(self)
    }
}

/// A handle on a layer of a [`Film`] (its index): resolve names once with
/// [`Film::layer_id`], then write pixels without lookups.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct LayerId(pub usize);

/// A rectangle of pixels: `[x0, x0 + width) × [y0, y0 + height)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TileRect {
    /// Left column.
    pub x0: usize,
    /// Top row.
    pub y0: usize,
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
}

/// A tile-sized buffer with the same layers as its film, addressed in film
/// (global) pixel coordinates. Allocated once per tile, never per pixel.
#[derive(Clone, Debug)]
pub struct Tile {
    rect: TileRect,
    layers: Vec<Layer>,
}

impl Tile {
    /// The pixels this tile covers.
    pub fn rect(&self) -> TileRect {
        self.rect
    }
    /// Sets the first `values.len()` channels of layer `id` at film pixel
    /// (x, y), which must lie inside [`Tile::rect`].
    #[inline]
    pub fn set(&mut self, id: LayerId, x: usize, y: usize, values: &[f32]) {
        let r = self.rect;
        self.layers[id.0].set_pixel(x - r.x0, y - r.y0, values);
    }
    /// Reads layer `id` at film pixel (x, y).
    #[inline]
    pub fn pixel(&self, id: LayerId, x: usize, y: usize, out: &mut [f32]) {
        let r = self.rect;
        self.layers[id.0].pixel(x - r.x0, y - r.y0, out);
    }
    /// The tile's buffer of layer `id` (local coordinates).
    pub fn layer_mut(&mut self, id: LayerId) -> &mut Layer {
        &mut self.layers[id.0]
    }
    /// Film pixel coordinates covered by the tile, row by row.
    pub fn pixels(&self) -> impl Iterator<Item = (usize, usize)> {
        let r = self.rect;
        (r.y0..r.y0 + r.height).flat_map(move |y| (r.x0..r.x0 + r.width).map(move |x| (x, y)))
    }
}

/// An image of `width × height` pixels with named layers and text metadata.
#[derive(Clone, Debug, PartialEq)]
pub struct Film {
    width: usize,
    height: usize,
    layers: Vec<Layer>,
    attributes: BTreeMap<String, String>,
}

impl Film {
    /// An empty film (no layers yet).
    pub fn new(width: usize, height: usize) -> Result<Film> {
        check_size(width, height, "film size")?;
        Ok(Film {
            width,
            height,
            layers: Vec::new(),
            attributes: BTreeMap::new(),
        })
    }
    /// Width in pixels.
    pub fn width(&self) -> usize {
        self.width
    }
    /// Height in pixels.
    pub fn height(&self) -> usize {
        self.height
    }
    /// Adds a zero-filled layer; errors if the name is taken.
    pub fn add_layer(&mut self, name: &str, channels: &[&str]) -> Result<LayerId> {
        let l = Layer::new(name, channels, self.width, self.height)?;
        self.push_layer(l)
    }
    /// Adds an existing layer of the film's size; errors if the name is taken.
    pub fn push_layer(&mut self, layer: Layer) -> Result<LayerId> {
        if layer.width != self.width || layer.height != self.height {
            return Err(Error::arg(
                "layer size",
                format!(
                    "layer {} is {}x{}, the film {}x{}",
                    display_layer_name(&layer.name),
                    layer.width,
                    layer.height,
                    self.width,
                    self.height
                ),
                "make layers the film's size",
            ));
        }
        if self.layer_id(&layer.name).is_some() {
            return Err(Error::arg(
                "layer name",
                format!("layer {} exists already", display_layer_name(&layer.name)),
                "give each layer a distinct name",
            ));
        }
        let full: Vec<String> = (0..layer.channel_count())
            .map(|c| layer.full_channel_name(c))
            .collect();
        for l in &self.layers {
            for c in 0..l.channel_count() {
                let f = l.full_channel_name(c);
                if full.contains(&f) {
                    return Err(Error::arg(
                        "layer name",
                        format!("channel {f:?} would exist twice in the file"),
                        "rename the layer or the channel",
                    ));
                }
            }
        }
        self.layers.push(layer);
        Ok(LayerId(self.layers.len() - 1))
    }
    /// The id of layer `name`.
    pub fn layer_id(&self, name: &str) -> Option<LayerId> {
        self.layers.iter().position(|l| l.name == name).map(LayerId)
    }
    /// The id of layer `name`, or else of a layer the file holds under one
    /// of its aliases ([`LAYER_ALIASES`]: `single` ↔ `group.1`).
    pub fn find_layer(&self, name: &str) -> Option<LayerId> {
        self.layer_id(name).or_else(|| {
            layer_aliases(name)
                .iter()
                .find_map(|alias| self.layer_id(alias))
        })
    }
    /// Layer `id`.
    pub fn layer(&self, id: LayerId) -> &Layer {
        &self.layers[id.0]
    }
    /// Layer `id`, mutable.
    pub fn layer_mut(&mut self, id: LayerId) -> &mut Layer {
        &mut self.layers[id.0]
    }
    /// Layer `name`, if present.
    pub fn layer_by_name(&self, name: &str) -> Option<&Layer> {
        self.layers.iter().find(|l| l.name == name)
    }
    /// Layer `name`, or an error naming `file` and listing the layers present.
    pub fn require_layer(&self, name: &str, file: &Path) -> Result<&Layer> {
        self.layer_by_name(name)
            .ok_or_else(|| self.missing_layer(name, file))
    }
    pub(crate) fn missing_layer(&self, name: &str, file: &Path) -> Error {
        // A typo (`group2`, `group.34`) is answered with the closest name.
        let closest = self
            .layers
            .iter()
            .filter(|l| !l.name.is_empty())
            .map(|l| (strsim::levenshtein(name, &l.name), l.name.as_str()))
            .min();
        let fix = match closest {
            Some((d, n)) if d <= 2 && !name.is_empty() => {
                format!("did you mean --layer {n}? (the default layer needs no flag)")
            }
            _ => "pick one of the layers present (--layer NAME; the default layer needs no flag)"
                .to_string(),
        };
        Error::input(
            file,
            format!("layer {}", display_layer_name(name)),
            format!("no such layer (present: {})", self.layer_list()),
            fix,
        )
    }
    /// Names of the layers, for messages: `(default), "single", ...`.
    pub fn layer_list(&self) -> String {
        if self.layers.is_empty() {
            return "none".into();
        }
        self.layers
            .iter()
            .map(|l| display_layer_name(&l.name))
            .collect::<Vec<_>>()
            .join(", ")
    }
    /// All layers, in insertion order.
    pub fn layers(&self) -> &[Layer] {
        &self.layers
    }
    /// Takes the layers out.
    pub fn into_layers(self) -> Vec<Layer> {
        self.layers
    }
    /// Sets a text attribute (written to EXR metadata: scene name, settings).
    pub fn set_attribute(&mut self, key: &str, value: &str) {
        self.attributes.insert(key.to_string(), value.to_string());
    }
    /// Text attributes, sorted by key.
    pub fn attributes(&self) -> &BTreeMap<String, String> {
        &self.attributes
    }
    /// Sets the first `values.len()` channels of layer `id` at pixel (x, y).
    #[inline]
    pub fn set(&mut self, id: LayerId, x: usize, y: usize, values: &[f32]) {
        self.layers[id.0].set_pixel(x, y, values);
    }
    /// The tiles of side `tile` (the last row and column may be smaller), in
    /// row-major order.
    pub fn tile_rects(&self, tile: usize) -> Vec<TileRect> {
        let t = tile.max(1);
        let mut v = Vec::new();
        for y0 in (0..self.height).step_by(t) {
            for x0 in (0..self.width).step_by(t) {
                v.push(TileRect {
                    x0,
                    y0,
                    width: t.min(self.width - x0),
                    height: t.min(self.height - y0),
                });
            }
        }
        v
    }
    /// A zero-filled buffer for `rect` with this film's layers.
    pub fn tile(&self, rect: TileRect) -> Tile {
        let layers = self
            .layers
            .iter()
            .map(|l| Layer {
                name: l.name.clone(),
                channels: l.channels.clone(),
                width: rect.width,
                height: rect.height,
                data: vec![0.0; l.channels.len() * rect.width * rect.height],
            })
            .collect();
        Tile { rect, layers }
    }
    /// Copies a tile's buffers into the film. Panics if the tile was not made
    /// by [`Film::tile`] on a film with the same layers and a rect inside it.
    pub fn write_tile(&mut self, tile: &Tile) {
        let r = tile.rect;
        for (dst, src) in self.layers.iter_mut().zip(&tile.layers) {
            for c in 0..dst.channel_count() {
                let (w, n) = (dst.width, dst.width * dst.height);
                let sp = src.plane(c);
                let dp = &mut dst.data[c * n..(c + 1) * n];
                for ty in 0..r.height {
                    let d0 = (r.y0 + ty) * w + r.x0;
                    dp[d0..d0 + r.width].copy_from_slice(&sp[ty * r.width..(ty + 1) * r.width]);
                }
            }
        }
    }
    /// Renders the film tile by tile in parallel (rayon): `shade` fills one
    /// [`Tile`] (set every pixel of every layer it owns). Tiles are merged in
    /// row-major order, so the result is the same for any thread count as
    /// long as `shade` depends only on the pixel.
    ///
    /// ```
    /// use cloudref::film::{Film, DEFAULT_LAYER};
    /// let mut film = Film::new(64, 48)?;
    /// let rgba = film.add_layer(DEFAULT_LAYER, &["R", "G", "B", "A"])?;
    /// let iters = film.add_layer("iters", &["0", "1", "2", "3", "4", "5", "6", "7"])?;
    /// film.render_tiles(32, |tile| {
    ///     let r = tile.rect();
    ///     for y in r.y0..r.y0 + r.height {
    ///         for x in r.x0..r.x0 + r.width {
    ///             tile.set(rgba, x, y, &[x as f32, y as f32, 0.0, 1.0]);
    ///             tile.set(iters, x, y, &[3.0; 8]);
    ///         }
    ///     }
    /// });
    /// assert_eq!(film.layer(rgba).get(40, 30, 1), 30.0);
    /// # Ok::<(), cloudref::Error>(())
    /// ```
    pub fn render_tiles<F>(&mut self, tile: usize, shade: F)
    where
        F: Fn(&mut Tile) + Sync,
    {
        let rects = self.tile_rects(tile);
        let this = &*self;
        let tiles: Vec<Tile> = rects
            .into_par_iter()
            .map(|r| {
                let mut t = this.tile(r);
                shade(&mut t);
                t
            })
            .collect();
        // Write-back in parallel over the channel planes (every tile's rows
        // of one plane by one worker): the planes are disjoint and each
        // sample is written once, so the film is that of serial `write_tile`s.
        let mut planes: Vec<(usize, usize, usize, &mut [f32])> = Vec::new();
        for (li, dst) in self.layers.iter_mut().enumerate() {
            let (w, n) = (dst.width, dst.width * dst.height);
            for (c, dp) in dst.data.chunks_mut(n.max(1)).enumerate() {
                planes.push((li, c, w, dp));
            }
        }
        planes.into_par_iter().for_each(|(li, c, w, dp)| {
            for t in &tiles {
                let r = t.rect;
                let sp = t.layers[li].plane(c);
                for ty in 0..r.height {
                    let d0 = (r.y0 + ty) * w + r.x0;
                    dp[d0..d0 + r.width].copy_from_slice(&sp[ty * r.width..(ty + 1) * r.width]);
                }
            }
        });
    }
}

/// The kind of an image file, found from its first bytes (not its name).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ImageFormat {
    /// OpenEXR (linear).
    Exr,
    /// PNG (8 or 16 bits a sample).
    Png,
}

/// A file read by [`read_image`]: its format and its layers.
#[derive(Clone, Debug)]
pub struct ImageFile {
    /// What the file was.
    pub format: ImageFormat,
    /// Its content. A PNG gives one [`DEFAULT_LAYER`] with channels `Y`,
    /// `Y A`, `R G B` or `R G B A`.
    pub film: Film,
}

/// The format of an OpenEXR or PNG file, from its magic bytes (not its name).
pub fn image_format(path: impl AsRef<Path>) -> Result<ImageFormat> {
    let path = path.as_ref();
    let mut head = [0u8; 8];
    {
        use std::io::Read;
        let mut f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
        let mut got = 0;
        while got < 8 {
            let n = f.read(&mut head[got..]).map_err(|e| Error::io(path, e))?;
            if n == 0 {
                break;
            }
            got += n;
        }
        if got < 4 {
            return Err(Error::input(
                path,
                "header",
                format!("file is {got} bytes long, too short to be an image"),
                "pass an OpenEXR or PNG file",
            ));
        }
    }
    if head[..4] == [0x76, 0x2f, 0x31, 0x01] {
        Ok(ImageFormat::Exr)
    } else if head == [0x89, b'P', b'N', b'G', 0x0d, 0x0a, 0x1a, 0x0a] {
        Ok(ImageFormat::Png)
    } else {
        Err(Error::input(
            path,
            "header",
            "neither OpenEXR nor PNG (unknown magic bytes)",
            "pass an OpenEXR (.exr) or PNG (.png) file",
        ))
    }
}

/// Reads an OpenEXR or PNG file (recognised by its magic bytes). PNG values
/// are mapped to floats as `domain` says.
pub fn read_image(path: impl AsRef<Path>, domain: PngDomain) -> Result<ImageFile> {
    let path = path.as_ref();
    match image_format(path)? {
        ImageFormat::Exr => Ok(ImageFile {
            format: ImageFormat::Exr,
            film: read_exr(path)?,
        }),
        ImageFormat::Png => {
            let layer = read_png(path, domain)?;
            let mut film = Film::new(layer.width(), layer.height())?;
            film.push_layer(layer)?;
            Ok(ImageFile {
                format: ImageFormat::Png,
                film,
            })
        }
    }
}

/// Reads layer `name` of an OpenEXR or PNG file (a PNG has only
/// [`DEFAULT_LAYER`]), or the layer the file holds under an alias of `name`
/// ([`LAYER_ALIASES`]), returned under `name`; returns the layer and the
/// file's format.
pub fn read_image_layer(
    path: impl AsRef<Path>,
    name: &str,
    domain: PngDomain,
) -> Result<(Layer, ImageFormat)> {
    let path = path.as_ref();
    let img = read_image(path, domain)?;
    let Some(id) = img.film.find_layer(name) else {
        return Err(img.film.missing_layer(name, path));
    };
    let format = img.format;
    let layer = img.film.into_layers().swap_remove(id.0);
    let layer = if layer.name() == name {
        layer
    } else {
        layer.renamed(name)?
    };
    Ok((layer, format))
}
