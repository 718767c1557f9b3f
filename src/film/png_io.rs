//! PNG files: 8-bit sRGB output of display-referred images, and PNG input
//! (8 or 16 bits, grey or colour, with or without alpha) for comparisons.

use super::Layer;
use crate::{Error, Result};
use image::ImageEncoder;
use std::path::Path;

/// The sRGB opto-electronic transfer function (IEC 61966-2-1): linear
/// display value `v` in [0, 1] → encoded value in [0, 1]:
/// `12.92 v` for `v ≤ 0.0031308`, else `1.055 v^(1/2.4) − 0.055`.
/// Inputs outside [0, 1] are clamped first. Evaluated in f64.
pub fn srgb_oetf(v: f64) -> f64 {
    let v = v.clamp(0.0, 1.0);
    if v <= 0.003_130_8 {
        12.92 * v
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    }
}

/// The inverse of [`srgb_oetf`] (the sRGB EOTF): encoded `e` in [0, 1] →
/// linear: `e / 12.92` for `e ≤ 0.04045`, else `((e + 0.055) / 1.055)^2.4`.
pub fn srgb_eotf(e: f64) -> f64 {
    let e = e.clamp(0.0, 1.0);
    if e <= 0.040_45 {
        e / 12.92
    } else {
        ((e + 0.055) / 1.055).powf(2.4)
    }
}

/// How PNG code values become floats when read.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum PngDomain {
    /// The stored code value divided by `2^bits − 1` (255 or 65535), for
    /// every channel: what an 8-bit framebuffer holds. The default, so two
    /// PNGs are compared code for code (one 8-bit step = 1/255).
    #[default]
    Code,
    /// Colour channels decoded to linear light with [`srgb_eotf`]; alpha
    /// stays `code / (2^bits − 1)`. For comparing a PNG with a linear EXR.
    Linear,
}

fn colour_channels(nc: usize) -> usize {
    match nc {
        2 | 4 => nc - 1,
        _ => nc,
    }
}

/// Writes `layer` as an 8-bit PNG, atomically. The layer holds an already
/// tone-mapped, **linear**, display-referred image in [0, 1] with 1 (grey),
/// 2 (grey, alpha), 3 (R, G, B) or 4 (R, G, B, A) channels. Colour channels
/// are encoded with [`srgb_oetf`], alpha stays linear; each value is clamped
/// to [0, 1] and rounded to the nearest code, `round(255 e)`. A NaN or
/// infinite sample is an error (it would be a bug upstream, not a colour).
pub fn write_png_srgb8(path: impl AsRef<Path>, layer: &Layer) -> Result<()> {
    let path = path.as_ref();
    let nc = layer.channel_count();
    if !(1..=4).contains(&nc) {
        return Err(Error::arg(
            "PNG layer",
            format!("{} has {nc} channels", path.display()),
            "pass a layer with 1 to 4 channels (Y, YA, RGB or RGBA)",
        ));
    }
    let (w, h) = (layer.width(), layer.height());
    let ncol = colour_channels(nc);
    let mut codes = vec![0u8; w * h * nc];
    for c in 0..nc {
        for (i, &v) in layer.plane(c).iter().enumerate() {
            if !v.is_finite() {
                return Err(Error::arg(
                    "PNG layer",
                    format!(
                        "channel {} at pixel ({}, {}) is {v}, writing {}",
                        layer.channels()[c],
                        i % w,
                        i / w,
                        path.display()
                    ),
                    "fix the non-finite value upstream",
                ));
            }
            let e = if c < ncol {
                srgb_oetf(v as f64)
            } else {
                (v as f64).clamp(0.0, 1.0)
            };
            codes[i * nc + c] = (e * 255.0).round() as u8;
        }
    }
    let ty = match nc {
        1 => image::ExtendedColorType::L8,
        2 => image::ExtendedColorType::La8,
        3 => image::ExtendedColorType::Rgb8,
        _ => image::ExtendedColorType::Rgba8,
    };
    write_png_codes(path, w, h, &codes, ty)
}

/// Writes 8-bit RGB codes (already encoded, e.g. a colour map's sRGB
/// entries), row-major, 3 bytes a pixel, as a PNG, atomically.
pub fn write_png_rgb8(
    path: impl AsRef<Path>,
    width: usize,
    height: usize,
    rgb: &[u8],
) -> Result<()> {
    let path = path.as_ref();
    if rgb.len() != width * height * 3 || width == 0 || height == 0 {
        return Err(Error::arg(
            "PNG buffer",
            format!("{} bytes for {width}x{height} RGB", rgb.len()),
            "pass width × height × 3 bytes",
        ));
    }
    write_png_codes(path, width, height, rgb, image::ExtendedColorType::Rgb8)
}

fn write_png_codes(
    path: &Path,
    w: usize,
    h: usize,
    codes: &[u8],
    ty: image::ExtendedColorType,
) -> Result<()> {
    let (wu, hu) = (
        u32::try_from(w).map_err(|_| Error::arg("PNG size", "too wide", ""))?,
        u32::try_from(h).map_err(|_| Error::arg("PNG size", "too tall", ""))?,
    );
    let mut bytes = Vec::new();
    image::codecs::png::PngEncoder::new(&mut bytes)
        .write_image(codes, wu, hu, ty)
        .map_err(|e| Error::arg("PNG encoding", format!("{}: {e}", path.display()), ""))?;
    crate::util::atomic::write_atomic(path, |wr| {
        wr.write_all(&bytes).map_err(|e| Error::io(path, e))
    })
}

/// Reads a PNG as a [`super::DEFAULT_LAYER`] layer with channels `Y`,
/// `Y A`, `R G B` or `R G B A` (palette images are expanded to RGB(A)), the
/// values mapped as `domain` says. Gamma and ICC chunks are ignored: the
/// stored codes are taken as sRGB.
pub fn read_png(path: impl AsRef<Path>, domain: PngDomain) -> Result<Layer> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let img =
        image::ImageReader::with_format(std::io::Cursor::new(&bytes), image::ImageFormat::Png)
            .decode()
            .map_err(|e| {
                Error::input(
                    path,
                    "PNG data",
                    format!("cannot decode: {e}"),
                    "re-create the file (it may be truncated or not a PNG)",
                )
            })?;
    let (w, h) = (img.width() as usize, img.height() as usize);
    use image::DynamicImage as D;
    let (names, scale, samples): (&[&str], f64, Vec<f64>) = match img {
        D::ImageLuma8(b) => (
            &["Y"],
            255.0,
            b.into_raw().into_iter().map(f64::from).collect(),
        ),
        D::ImageLumaA8(b) => (
            &["Y", "A"],
            255.0,
            b.into_raw().into_iter().map(f64::from).collect(),
        ),
        D::ImageRgb8(b) => (
            &["R", "G", "B"],
            255.0,
            b.into_raw().into_iter().map(f64::from).collect(),
        ),
        D::ImageRgba8(b) => (
            &["R", "G", "B", "A"],
            255.0,
            b.into_raw().into_iter().map(f64::from).collect(),
        ),
        D::ImageLuma16(b) => (
            &["Y"],
            65535.0,
            b.into_raw().into_iter().map(f64::from).collect(),
        ),
        D::ImageLumaA16(b) => (
            &["Y", "A"],
            65535.0,
            b.into_raw().into_iter().map(f64::from).collect(),
        ),
        D::ImageRgb16(b) => (
            &["R", "G", "B"],
            65535.0,
            b.into_raw().into_iter().map(f64::from).collect(),
        ),
        D::ImageRgba16(b) => (
            &["R", "G", "B", "A"],
            65535.0,
            b.into_raw().into_iter().map(f64::from).collect(),
        ),
        other => {
            let b = other.into_rgba16();
            (
                &["R", "G", "B", "A"],
                65535.0,
                b.into_raw().into_iter().map(f64::from).collect(),
            )
        }
    };
    let nc = names.len();
    let ncol = colour_channels(nc);
    let vals: Vec<f32> = samples
        .iter()
        .enumerate()
        .map(|(i, &s)| {
            let e = s / scale;
            let v = if domain == PngDomain::Linear && i % nc < ncol {
                srgb_eotf(e)
            } else {
                e
            };
            v as f32
        })
        .collect();
    Layer::from_interleaved(super::DEFAULT_LAYER, names, w, h, &vals)
        .map_err(|e| Error::input(path, "IHDR", e.to_string(), ""))
}
