//! Multi-layer OpenEXR files: every layer of a [`Film`] in one single-part
//! scan-line file, f32 samples, lossless compression (ZIPS by default), so
//! reading gives back the written bits.
//!
//! Channel names follow the OpenEXR layer convention (`layer.channel`, bare
//! names for the main layer), which oiiotool, Blender and tev read as layers.
//! The file also carries one text attribute, `cloudref`, holding JSON
//! `{"layers": [[name, [channels...]], ...], "attributes": {key: value}}`:
//! the layer order, the channel order (OpenEXR itself stores channels sorted
//! by name) and the film's metadata (scene name, settings). One attribute,
//! not one per key, because the `exr` crate keeps custom attributes in a
//! hash map whose order varies between runs: with one, the same film always
//! gives the same bytes. A file without it (written by another tool) is
//! read with channels in the order R, G, B, A, then the rest as stored, and
//! layers sorted by name, the main layer first.
//!
//! f16 and u32 channels are converted to f32 on reading (f16 exactly).
//! Multi-part files are read too: a part's `name` attribute, when present,
//! prefixes its channels as a layer. The data window's size is the image
//! size; its offset and the display window are ignored.

use super::{display_layer_name, Film, Layer, MAX_PIXELS};
use crate::{Error, Result};
use exr::prelude as x;
use exr::prelude::traits::{ReadChannels, ReadLayers, WritableImage};
use std::collections::BTreeMap;
use std::path::Path;

const META_KEY: &str = "cloudref";

/// Escapes every non-ASCII character as `\uXXXX` so the JSON fits an EXR
/// text attribute (bytes, not UTF-8) and reads back unchanged.
fn ascii_json(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for ch in s.chars() {
        if ch.is_ascii() {
            out.push(ch);
        } else {
            let mut buf = [0u16; 2];
            for u in ch.encode_utf16(&mut buf) {
                out.push_str(&format!("\\u{u:04x}"));
            }
        }
    }
    out
}

/// Lossless OpenEXR compressions (every one gives back the written bits).
///
/// Deflate is slow for f32 planes. On a 2-core x86-64 machine with other
/// work running, an 800×600 film of 49 channels of smooth data
/// (94 MB raw) took 0.40 s to write uncompressed, 1.2 s with
/// [`ExrCompression::Zips`] (16 MB) and 2.5 s with [`ExrCompression::Zip`];
/// reading the ZIPS file took 0.38 s (`cargo bench --bench compare -- --noplot`,
/// group `exr_800x600_49ch`, which also prints the file sizes).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ExrCompression {
    /// No compression: fastest, largest.
    None,
    /// Run-length encoding (helps only on flat regions).
    Rle,
    /// Deflate, one scan line a block (`ZIPS`): the default.
    #[default]
    Zips,
    /// Deflate, 16 scan lines a block (`ZIP`).
    Zip,
    /// Wavelet (`PIZ`): smallest on noisy data, slow to read.
    Piz,
}

/// Writes every layer of `film` to `path` as OpenEXR (f32, lossless
/// [`ExrCompression::Zips`]), atomically.
pub fn write_exr(path: impl AsRef<Path>, film: &Film) -> Result<()> {
    write_exr_with(path, film, ExrCompression::default())
}

/// [`write_exr`] with a chosen compression.
pub fn write_exr_with(
    path: impl AsRef<Path>,
    film: &Film,
    compression: ExrCompression,
) -> Result<()> {
    let path = path.as_ref();
    if film.layers().is_empty() {
        return Err(Error::arg(
            "film",
            format!("no layers to write to {}", path.display()),
            "add a layer before writing",
        ));
    }
    let mut channels: Vec<x::AnyChannel<x::FlatSamples>> = Vec::new();
    for l in film.layers() {
        for c in 0..l.channel_count() {
            let name = l.full_channel_name(c);
            let text = x::Text::new_or_none(&name)
                .ok_or_else(|| Error::arg("channel name", format!("{name:?} is not ASCII"), ""))?;
            channels.push(x::AnyChannel::new(
                text,
                x::FlatSamples::F32(l.plane(c).to_vec()),
            ));
        }
    }
    let meta = serde_json::json!({
        "layers": film.layers().iter().map(|l| (l.name(), l.channels())).collect::<Vec<_>>(),
        "attributes": film.attributes(),
    });
    let meta = ascii_json(&meta.to_string());
    let mut attrs = x::LayerAttributes {
        software_name: Some(x::Text::from(concat!(
            "cloudref ",
            env!("CARGO_PKG_VERSION")
        ))),
        ..Default::default()
    };
    attrs.other.insert(
        x::Text::from(META_KEY),
        x::AttributeValue::Text(
            x::Text::new_or_none(&meta)
                .ok_or_else(|| Error::arg("film attributes", "not encodable", ""))?,
        ),
    );
    let layer = x::Layer::new(
        (film.width(), film.height()),
        attrs,
        x::Encoding {
            compression: match compression {
                ExrCompression::None => x::Compression::Uncompressed,
                ExrCompression::Rle => x::Compression::RLE,
                ExrCompression::Zips => x::Compression::ZIP1,
                ExrCompression::Zip => x::Compression::ZIP16,
                ExrCompression::Piz => x::Compression::PIZ,
            },
            blocks: x::Blocks::ScanLines,
            line_order: x::LineOrder::Increasing,
        },
        x::AnyChannels::sort(x::SmallVec::from_vec(channels)),
    );
    let image = x::Image::from_layer(layer);
    let mut bytes = std::io::Cursor::new(Vec::new());
    {
        image
            .write()
            .to_buffered(&mut bytes)
            .map_err(|e| Error::arg("OpenEXR encoding", e.to_string(), ""))?;
    }
    crate::util::atomic::write_atomic(path, |w| {
        w.write_all(bytes.get_ref()).map_err(|e| Error::io(path, e))
    })
}

fn exr_error(path: &Path, e: x::Error) -> Error {
    match e {
        x::Error::Io(io) if io.kind() == std::io::ErrorKind::UnexpectedEof => Error::input(
            path,
            "OpenEXR data",
            "file is truncated",
            "re-create the file (it was cut short)",
        ),
        x::Error::Io(io) => Error::io(path, io),
        x::Error::Invalid(m) => Error::input(
            path,
            "OpenEXR data",
            format!("invalid or truncated file: {m}"),
            "re-create the file",
        ),
        x::Error::NotSupported(m) => Error::input(
            path,
            "OpenEXR data",
            format!("unsupported content: {m}"),
            "write a flat (non-deep) scan-line or tiled EXR",
        ),
        x::Error::Aborted => Error::input(path, "OpenEXR data", "reading aborted", ""),
    }
}

type Meta = (Vec<(String, Vec<String>)>, BTreeMap<String, String>);

fn parse_meta(text: &str) -> Option<Meta> {
    #[derive(serde::Deserialize)]
    struct M {
        layers: Vec<(String, Vec<String>)>,
        attributes: BTreeMap<String, String>,
    }
    let m: M = serde_json::from_str(text).ok()?;
    Some((m.layers, m.attributes))
}

fn split_name(full: &str) -> (&str, &str) {
    match full.rfind('.') {
        Some(i) => (&full[..i], &full[i + 1..]),
        None => ("", full),
    }
}

/// The most samples (pixels × channels, all parts) [`read_exr`] decodes: 4 GiB of f32.
pub const MAX_SAMPLES: usize = 1 << 30;

/// Reads every layer of an OpenEXR file.
pub fn read_exr(path: impl AsRef<Path>) -> Result<Film> {
    let path = path.as_ref();
    // Check the declared sizes before decoding: the decoder allocates what
    // the header claims (a 3.6 kB fuzzed file asked for 16 GB).
    let declared =
        exr::meta::MetaData::read_from_file(path, false).map_err(|e| exr_error(path, e))?;
    let mut samples = 0usize;
    for h in declared.headers.iter() {
        let (w, hh) = (h.layer_size.width(), h.layer_size.height());
        if w == 0 || hh == 0 || w.saturating_mul(hh) > MAX_PIXELS {
            return Err(Error::input(
                path,
                "dataWindow",
                format!("image size {w}x{hh} is out of range"),
                "re-create the file",
            ));
        }
        samples = samples.saturating_add(w * hh * h.channels.list.len().max(1));
    }
    if samples > MAX_SAMPLES {
        return Err(Error::input(
            path,
            "channels",
            format!("{samples} samples in all parts, at most {MAX_SAMPLES} are read"),
            "re-create the file with fewer layers or pixels",
        ));
    }
    let image = x::read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .all_layers()
        .all_attributes()
        .from_file(path)
        .map_err(|e| exr_error(path, e))?;
    let mut size: Option<(usize, usize)> = None;
    let mut meta: Option<Meta> = None;
    // full channel name -> samples
    let mut found: Vec<(String, Vec<f32>)> = Vec::new();
    for part in &image.layer_data {
        let (w, h) = (part.size.0, part.size.1);
        if w == 0 || h == 0 || w.saturating_mul(h) > MAX_PIXELS {
            return Err(Error::input(
                path,
                "dataWindow",
                format!("image size {w}x{h} is out of range"),
                "",
            ));
        }
        match size {
            None => size = Some((w, h)),
            Some(s) if s != (w, h) => {
                return Err(Error::input(
                    path,
                    "dataWindow",
                    format!("parts have different sizes ({}x{} and {w}x{h})", s.0, s.1),
                    "write all layers at the same resolution",
                ))
            }
            _ => {}
        }
        if let Some(x::AttributeValue::Text(t)) =
            part.attributes.other.get(&x::Text::from(META_KEY))
        {
            meta = meta.or_else(|| parse_meta(&t.to_string()));
        }
        let prefix = part
            .attributes
            .layer_name
            .as_ref()
            .map(|n| n.to_string())
            .filter(|_| image.layer_data.len() > 1);
        for ch in &part.channel_data.list {
            let name = ch.name.to_string();
            let full = match &prefix {
                Some(p) if !p.is_empty() => format!("{p}.{name}"),
                _ => name,
            };
            let values: Vec<f32> = ch.sample_data.values_as_f32().collect();
            if values.len() != w * h {
                return Err(Error::input(
                    path,
                    format!("channel {full:?}"),
                    "subsampled channels are not supported",
                    "write every channel at full resolution",
                ));
            }
            found.push((full, values));
        }
    }
    let (w, h) =
        size.ok_or_else(|| Error::input(path, "channels", "the file holds no image", ""))?;
    // group by layer
    let mut groups: BTreeMap<String, Vec<(String, Vec<f32>)>> = BTreeMap::new();
    for (full, v) in found {
        let (l, c) = split_name(&full);
        groups
            .entry(l.to_string())
            .or_default()
            .push((c.to_string(), v));
    }
    let mut order: Vec<(String, Vec<String>)> = Vec::new();
    let mut attributes = BTreeMap::new();
    if let Some((layers, attrs)) = meta {
        // Trust the stored order only if it names exactly the channels present.
        let matches = layers.len() == groups.len()
            && layers.iter().all(|(l, cs)| {
                groups.get(l).is_some_and(|g| {
                    g.len() == cs.len() && cs.iter().all(|c| g.iter().any(|(n, _)| n == c))
                })
            });
        if matches {
            order = layers;
        }
        attributes = attrs;
    }
    if order.is_empty() {
        for (l, chans) in &groups {
            let mut names: Vec<String> = chans.iter().map(|(n, _)| n.clone()).collect();
            let rank = |n: &str| {
                ["R", "G", "B", "A"]
                    .iter()
                    .position(|k| *k == n)
                    .unwrap_or(4)
            };
            names.sort_by_key(|n| rank(n)); // stable: others keep file order
            order.push((l.clone(), names));
        }
    }
    let mut film = Film::new(w, h)?;
    for (lname, chans) in order {
        let Some(mut g) = groups.remove(&lname) else {
            continue;
        };
        let mut data = Vec::with_capacity(chans.len() * w * h);
        for c in &chans {
            let i = g
                .iter()
                .position(|(n, _)| n == c)
                .ok_or_else(|| Error::input(path, format!("channel {c:?}"), "missing", ""))?;
            data.extend_from_slice(&g.swap_remove(i).1);
        }
        let refs: Vec<&str> = chans.iter().map(|s| s.as_str()).collect();
        let layer = Layer::from_planes(&lname, &refs, w, h, data).map_err(|e| {
            Error::input(
                path,
                format!("layer {}", display_layer_name(&lname)),
                e.to_string(),
                "",
            )
        })?;
        film.push_layer(layer).map_err(|e| {
            Error::input(
                path,
                format!("layer {}", display_layer_name(&lname)),
                e.to_string(),
                "",
            )
        })?;
    }
    for (k, v) in attributes {
        film.set_attribute(&k, &v);
    }
    Ok(film)
}

/// Reads layer `name` of an OpenEXR file ([`super::DEFAULT_LAYER`] for the
/// main image); errors naming the file and the layers present if absent.
pub fn read_exr_layer(path: impl AsRef<Path>, name: &str) -> Result<Layer> {
    let path = path.as_ref();
    let film = read_exr(path)?;
    let Some(id) = film.layer_id(name) else {
        return Err(film.missing_layer(name, path));
    };
    Ok(film.into_layers().swap_remove(id.0))
}
