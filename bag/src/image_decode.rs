//! Pixels out of a `sensor_msgs/Image`: colour (`rgb8`, `bgr8`, `rgba8`, `bgra8`, `mono8`),
//! grey (`mono8`) and depth (`16UC1`/`mono16` in mm, `32FC1` in m), honouring `step` (row
//! padding) and `is_bigendian`.
//!
//! Depth conventions (REP 118): 16-bit depth is millimetres with 0 = no reading; float depth is
//! metres with NaN/±Inf = no reading.

use crate::error::BagError;
use crate::msgs::sensor_msgs::Image;

/// A tightly packed image: `width * height` pixels, row-major, top row first.
#[derive(Debug, Clone, PartialEq)]
pub struct DecodedImage<T> {
    /// Columns (px).
    pub width: u32,
    /// Rows (px).
    pub height: u32,
    /// Pixels.
    pub pixels: Vec<T>,
}

fn image_err(img: &Image, reason: impl Into<String>) -> BagError {
    BagError::Image {
        encoding: img.encoding.clone(),
        reason: reason.into(),
    }
}

/// The `height` rows of `img`, each `width * bpp` bytes, after checking `step` and the data size.
fn rows(img: &Image, bpp: u64) -> Result<Vec<&[u8]>, BagError> {
    let row_bytes = u64::from(img.width) * bpp;
    let step = u64::from(img.step);
    if step < row_bytes {
        return Err(image_err(
            img,
            format!("step {step} is less than width {} × {bpp} bytes", img.width),
        ));
    }
    let needed = if img.height == 0 {
        0
    } else {
        (u64::from(img.height) - 1) * step + row_bytes
    };
    if (img.data.len() as u64) < needed {
        return Err(image_err(
            img,
            format!(
                "{} data bytes, need {needed} for {}×{} with step {step}",
                img.data.len(),
                img.width,
                img.height
            ),
        ));
    }
    if row_bytes == 0 {
        return Ok(Vec::new()); // zero-width image: no pixels, however many rows it claims
    }
    // Both fit in usize: `needed <= data.len()`.
    let (step, row_bytes) = (step as usize, row_bytes as usize);
    Ok((0..img.height as usize)
        .map(|r| &img.data[r * step..r * step + row_bytes])
        .collect())
}

fn unsupported(img: &Image, expected: &str) -> BagError {
    image_err(img, format!("unsupported here, expected one of {expected}"))
}

/// Colour pixels from `rgb8`, `bgr8`, `rgba8`, `bgra8` (alpha dropped) or `mono8` (grey
/// replicated).
///
/// # Errors
/// [`BagError::Image`] naming the encoding found for any other encoding, a `step` shorter than a
/// row, or too little data.
pub fn image_to_rgb8(img: &Image) -> Result<DecodedImage<[u8; 3]>, BagError> {
    let (bpp, order): (u64, [usize; 3]) = match img.encoding.as_str() {
        "rgb8" => (3, [0, 1, 2]),
        "bgr8" => (3, [2, 1, 0]),
        "rgba8" => (4, [0, 1, 2]),
        "bgra8" => (4, [2, 1, 0]),
        "mono8" | "8UC1" => (1, [0, 0, 0]),
        _ => return Err(unsupported(img, "rgb8, bgr8, rgba8, bgra8, mono8")),
    };
    let rows = rows(img, bpp)?; // validated first: bounds the allocation below
    let mut pixels = Vec::with_capacity(rows.len() * img.width as usize);
    for row in rows {
        for px in row.chunks_exact(bpp as usize) {
            pixels.push([px[order[0]], px[order[1]], px[order[2]]]);
        }
    }
    Ok(DecodedImage {
        width: img.width,
        height: img.height,
        pixels,
    })
}

/// Grey pixels from `mono8` (or `8UC1`).
///
/// # Errors
/// [`BagError::Image`] naming the encoding found for any other encoding or a bad layout.
pub fn image_to_mono8(img: &Image) -> Result<DecodedImage<u8>, BagError> {
    if !matches!(img.encoding.as_str(), "mono8" | "8UC1") {
        return Err(unsupported(img, "mono8, 8UC1"));
    }
    let pixels = rows(img, 1)?.concat();
    Ok(DecodedImage {
        width: img.width,
        height: img.height,
        pixels,
    })
}

/// 16-bit samples of a 2-byte encoding, in the byte order `is_bigendian` gives.
fn u16_samples(img: &Image) -> Result<Vec<u16>, BagError> {
    let big = img.is_bigendian != 0;
    let rows = rows(img, 2)?;
    let mut out = Vec::with_capacity(rows.len() * img.width as usize);
    for row in rows {
        out.extend(row.chunks_exact(2).map(|b| {
            let b = [b[0], b[1]];
            if big {
                u16::from_be_bytes(b)
            } else {
                u16::from_le_bytes(b)
            }
        }));
    }
    Ok(out)
}

/// 32-bit float samples of `32FC1`, in the byte order `is_bigendian` gives.
fn f32_samples(img: &Image) -> Result<Vec<f32>, BagError> {
    let big = img.is_bigendian != 0;
    let rows = rows(img, 4)?;
    let mut out = Vec::with_capacity(rows.len() * img.width as usize);
    for row in rows {
        out.extend(row.chunks_exact(4).map(|b| {
            let b = [b[0], b[1], b[2], b[3]];
            if big {
                f32::from_be_bytes(b)
            } else {
                f32::from_le_bytes(b)
            }
        }));
    }
    Ok(out)
}

/// Depth in millimetres (0 = no reading) from `16UC1`/`mono16` (taken as mm) or `32FC1` (metres:
/// rounded to the nearest mm; NaN, ±Inf, values ≤ 0 or above 65.535 m become 0).
///
/// # Errors
/// [`BagError::Image`] naming the encoding found for any other encoding or a bad layout.
pub fn image_to_depth_mm(img: &Image) -> Result<DecodedImage<u16>, BagError> {
    let pixels = match img.encoding.as_str() {
        "16UC1" | "mono16" => u16_samples(img)?,
        "32FC1" => f32_samples(img)?
            .into_iter()
            .map(|m| {
                let mm = (f64::from(m) * 1000.0).round();
                if mm >= 1.0 && mm <= f64::from(u16::MAX) {
                    mm as u16
                } else {
                    0
                }
            })
            .collect(),
        _ => return Err(unsupported(img, "16UC1, mono16 (mm), 32FC1 (m)")),
    };
    Ok(DecodedImage {
        width: img.width,
        height: img.height,
        pixels,
    })
}

/// Depth in metres (NaN = no reading) from `32FC1` (as stored; ±Inf kept) or `16UC1`/`mono16`
/// (mm / 1000; 0 becomes NaN).
///
/// # Errors
/// [`BagError::Image`] naming the encoding found for any other encoding or a bad layout.
pub fn image_to_depth_m(img: &Image) -> Result<DecodedImage<f32>, BagError> {
    let pixels = match img.encoding.as_str() {
        "32FC1" => f32_samples(img)?,
        "16UC1" | "mono16" => u16_samples(img)?
            .into_iter()
            .map(|mm| {
                if mm == 0 {
                    f32::NAN
                } else {
                    f32::from(mm) / 1000.0
                }
            })
            .collect(),
        _ => return Err(unsupported(img, "32FC1 (m), 16UC1, mono16 (mm)")),
    };
    Ok(DecodedImage {
        width: img.width,
        height: img.height,
        pixels,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn img(encoding: &str, width: u32, height: u32, step: u32, big: u8, data: Vec<u8>) -> Image {
        Image {
            encoding: encoding.into(),
            width,
            height,
            step,
            is_bigendian: big,
            data,
            ..Default::default()
        }
    }

    #[test]
    fn bgr8_with_row_padding_is_swapped_and_unpadded() {
        // 2×2 bgr8, step 8 (2 padding bytes per row, set to 99 to catch misuse).
        let data = vec![1, 2, 3, 4, 5, 6, 99, 99, 7, 8, 9, 10, 11, 12, 99, 99];
        let out = image_to_rgb8(&img("bgr8", 2, 2, 8, 0, data)).unwrap();
        assert_eq!(
            out.pixels,
            vec![[3, 2, 1], [6, 5, 4], [9, 8, 7], [12, 11, 10]]
        );
        let rgb = image_to_rgb8(&img("rgb8", 1, 1, 3, 0, vec![10, 20, 30])).unwrap();
        assert_eq!(rgb.pixels, vec![[10, 20, 30]]);
        let mono = image_to_rgb8(&img("mono8", 2, 1, 2, 0, vec![5, 6])).unwrap();
        assert_eq!(mono.pixels, vec![[5, 5, 5], [6, 6, 6]]);
        let grey = image_to_mono8(&img("mono8", 2, 2, 3, 0, vec![1, 2, 0, 3, 4, 0])).unwrap();
        assert_eq!(grey.pixels, vec![1, 2, 3, 4]);
    }

    #[test]
    fn depth_16uc1_honours_endianness() {
        // 1000 mm = 0x03E8.
        let le = image_to_depth_mm(&img("16UC1", 1, 1, 2, 0, vec![0xE8, 0x03])).unwrap();
        let be = image_to_depth_mm(&img("16UC1", 1, 1, 2, 1, vec![0x03, 0xE8])).unwrap();
        assert_eq!((le.pixels[0], be.pixels[0]), (1000, 1000));
        let m = image_to_depth_m(&img("16UC1", 2, 1, 4, 0, vec![0xE8, 0x03, 0, 0])).unwrap();
        assert_eq!(m.pixels[0], 1.0);
        assert!(m.pixels[1].is_nan());
    }

    #[test]
    fn depth_32fc1_converts_to_mm_with_invalid_as_zero() {
        let vals = [1.2345f32, f32::NAN, -1.0, 70.0, f32::INFINITY];
        let mut data = Vec::new();
        for v in vals {
            data.extend_from_slice(&v.to_be_bytes());
        }
        let out = image_to_depth_mm(&img("32FC1", 5, 1, 20, 1, data.clone())).unwrap();
        assert_eq!(out.pixels, vec![1235, 0, 0, 0, 0]);
        let m = image_to_depth_m(&img("32FC1", 5, 1, 20, 1, data)).unwrap();
        assert_eq!(m.pixels[0], 1.2345);
        assert!(m.pixels[4].is_infinite());
    }

    #[test]
    fn errors_name_the_encoding_and_the_problem() {
        let e = image_to_rgb8(&img("yuv422", 1, 1, 2, 0, vec![0, 0]))
            .unwrap_err()
            .to_string();
        assert!(e.contains("yuv422") && e.contains("rgb8"), "{e}");
        let e = image_to_depth_mm(&img("16UC1", 2, 2, 3, 0, vec![0; 8]))
            .unwrap_err()
            .to_string();
        assert!(e.contains("step 3"), "{e}");
        let e = image_to_depth_mm(&img("16UC1", 2, 2, 4, 0, vec![0; 7]))
            .unwrap_err()
            .to_string();
        assert!(e.contains("7 data bytes, need 8"), "{e}");
        let e = image_to_mono8(&img("rgb8", 1, 1, 3, 0, vec![0; 3]))
            .unwrap_err()
            .to_string();
        assert!(e.contains("\"rgb8\""), "{e}");
    }

    #[test]
    fn absurd_dimensions_are_errors_not_overflows() {
        let e = image_to_depth_mm(&img("16UC1", 1, u32::MAX, u32::MAX, 0, vec![0; 16]))
            .unwrap_err()
            .to_string();
        assert!(e.contains("16 data bytes"), "{e}");
        let e = image_to_rgb8(&img("rgba8", u32::MAX, 2, u32::MAX, 0, vec![]))
            .unwrap_err()
            .to_string();
        assert!(e.contains("step 4294967295 is less than width"), "{e}");
        let empty = image_to_mono8(&img("mono8", 0, u32::MAX, 0, 0, vec![])).unwrap();
        assert!(empty.pixels.is_empty());
    }

    #[test]
    fn a_last_row_without_padding_is_accepted() {
        let out = image_to_mono8(&img("mono8", 2, 2, 4, 0, vec![1, 2, 0, 0, 3, 4])).unwrap();
        assert_eq!(out.pixels, vec![1, 2, 3, 4]);
    }
}
