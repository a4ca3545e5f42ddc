//! Depth in millimetres out of a `sensor_msgs/CompressedImage` written by ROS's
//! `compressed_depth_image_transport` (the `.../compressedDepth` topics of a RealSense bag).
//!
//! The layout follows `ros-perception/image_transport_plugins`,
//! `compressed_depth_image_transport/src/codec.cpp` (`decodeCompressedDepthImage`) and
//! `include/compressed_depth_image_transport/compression_common.h` (`ConfigHeader`):
//!
//! - `format` is `"<encoding>; compressedDepth <codec>"`, `<encoding>` being `16UC1` or `32FC1`
//!   and `<codec>` `png` or `rvl`; a bare `"...; compressedDepth"` (or no `;` at all, an older
//!   transport) means `png`.
//! - `data` starts with a 12-byte `ConfigHeader`: `int32 format` (the enum `compressionFormat`,
//!   `INV_DEPTH = 0`, written for both encodings), then `float32 depthParam[2]` =
//!   (depthQuantA, depthQuantB); native byte order, i.e. little-endian on every ROS platform.
//!   The rest is the compressed 16-bit single-channel image.
//! - `16UC1`: the 16-bit image holds the millimetres (0 = no reading).
//! - `32FC1`: it holds quantised inverse depth q: depth = depthQuantA / (q − depthQuantB) metres,
//!   q = 0 = no reading (the encoder wrote q = depthQuantA / depth + depthQuantB).
//! - `rvl`: `uint32 cols, uint32 rows`, then Wilson's RVL stream ("Fast Lossless Depth Image
//!   Compression", SIGCHI'17; `rvl_codec.cpp`): 32-bit words read as nibbles from the top, each a
//!   3-bit group of a variable-length integer (low group first, bit 3 = more follow), coding
//!   alternating runs of zeros and non-zeros, the non-zeros as zigzag deltas from the previous
//!   non-zero value.

use std::io::Cursor;

use image::{DynamicImage, ImageFormat, ImageReader};

use crate::error::BagError;
use crate::image_decode::DecodedImage;
use crate::msgs::sensor_msgs::CompressedImage;

/// Size of `ConfigHeader` (int32 + 2 × float32).
pub const CONFIG_HEADER_BYTES: usize = 12;

/// The raw encoding a compressedDepth image was made from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DepthEncoding {
    /// `16UC1`: millimetres.
    Mm16,
    /// `32FC1`: metres, stored as quantised inverse depth.
    Metres32,
}

/// The codec of the 16-bit image after the header.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DepthCodec {
    /// A 16-bit grey PNG.
    Png,
    /// Wilson's RVL.
    Rvl,
}

/// True when `format` names the compressedDepth transport (whatever its codec).
pub fn is_compressed_depth(format: &str) -> bool {
    format.contains("compressedDepth")
}

/// Parses a compressedDepth `format` string, as `decodeCompressedDepthImage` does.
///
/// # Errors
/// A message saying what was expected (the caller names the format), for an encoding other than
/// `16UC1`/`32FC1` or a codec other than `png`/`rvl`.
pub fn parse_format(format: &str) -> Result<(DepthEncoding, DepthCodec), String> {
    let (encoding, rest) = match format.find(';') {
        Some(i) => (&format[..i], &format[i..]),
        None => (format, ""),
    };
    let codec = if rest.is_empty() || rest.contains("compressedDepth png") {
        DepthCodec::Png
    } else if rest.contains("compressedDepth rvl") {
        DepthCodec::Rvl
    } else if rest.contains("compressedDepth") && !rest.contains("compressedDepth ") {
        DepthCodec::Png
    } else {
        return Err(
            "unknown compressedDepth codec; expected \"16UC1; compressedDepth png\" (or rvl, or 32FC1)"
                .into(),
        );
    };
    let encoding = match encoding.trim() {
        "16UC1" | "mono16" => DepthEncoding::Mm16,
        "32FC1" => DepthEncoding::Metres32,
        other => {
            return Err(format!(
                "depth encoding {other:?}; expected 16UC1 (mm) or 32FC1 (m)"
            ))
        }
    };
    Ok((encoding, codec))
}

/// Inverse-depth dequantisation of `32FC1; compressedDepth`: depth = a / (q − b) metres (in
/// `f32`, as the transport computes it); q = 0 is no reading (NaN).
pub fn inverse_depth_m(q: u16, a: f32, b: f32) -> f32 {
    if q == 0 {
        f32::NAN
    } else {
        a / (q as f32 - b)
    }
}

/// Metres → millimetres, rounded; NaN, ±Inf, ≤ 0.5 mm or above 65.535 m become 0 (no reading).
fn metres_to_mm(m: f32) -> u16 {
    let mm = (f64::from(m) * 1000.0).round();
    if mm >= 1.0 && mm <= f64::from(u16::MAX) {
        mm as u16
    } else {
        0
    }
}

/// Reads RVL's variable-length integers from little-endian 32-bit words.
struct RvlReader<'a> {
    words: std::slice::ChunksExact<'a, u8>,
    word: u32,
    nibbles: u32,
}

impl RvlReader<'_> {
    fn vle(&mut self) -> Result<u32, String> {
        let mut value = 0u32;
        let mut shift = 0u32;
        loop {
            if self.nibbles == 0 {
                let w = self
                    .words
                    .next()
                    .ok_or("RVL stream ends before the last pixel")?;
                self.word = u32::from_le_bytes([w[0], w[1], w[2], w[3]]);
                self.nibbles = 8;
            }
            let nibble = self.word >> 28;
            self.word <<= 4;
            self.nibbles -= 1;
            if shift > 30 {
                return Err("RVL value longer than 32 bits".into());
            }
            value |= (nibble & 7) << shift;
            shift += 3;
            if nibble & 8 == 0 {
                return Ok(value);
            }
        }
    }
}

/// Decodes `uint32 cols, uint32 rows, RVL words` into 16-bit samples (`rvl_codec.cpp`,
/// `DecompressRVL`), refusing a stream that claims more pixels than it could hold (the
/// transport's own bound: at most 5 pixels per byte) or runs past the image.
pub fn decode_rvl(bytes: &[u8]) -> Result<DecodedImage<u16>, String> {
    if bytes.len() < 8 {
        return Err(format!(
            "{} RVL bytes; expected at least 8 (cols, rows)",
            bytes.len()
        ));
    }
    let cols = u32::from_le_bytes([bytes[0], bytes[1], bytes[2], bytes[3]]);
    let rows = u32::from_le_bytes([bytes[4], bytes[5], bytes[6], bytes[7]]);
    let n = u64::from(cols) * u64::from(rows);
    if n == 0 || n > (bytes.len() as u64 - 8) * 5 {
        return Err(format!(
            "RVL image claims {cols}×{rows} pixels in {} bytes",
            bytes.len()
        ));
    }
    let n = n as usize; // ≤ 5 × len
    let mut r = RvlReader {
        words: bytes[8..].chunks_exact(4),
        word: 0,
        nibbles: 0,
    };
    let mut out = Vec::with_capacity(n);
    let mut previous = 0u16;
    while out.len() < n {
        let zeros = r.vle()? as usize;
        if zeros > n - out.len() {
            return Err("RVL run of zeros runs past the image".into());
        }
        out.resize(out.len() + zeros, 0);
        let nonzeros = r.vle()? as usize;
        if nonzeros > n - out.len() {
            return Err("RVL run of values runs past the image".into());
        }
        for _ in 0..nonzeros {
            let p = r.vle()?;
            let delta = ((p >> 1) as i32) ^ -((p & 1) as i32);
            previous = (i32::from(previous).wrapping_add(delta)) as u16;
            out.push(previous);
        }
    }
    Ok(DecodedImage {
        width: cols,
        height: rows,
        pixels: out,
    })
}

/// Decodes a 16-bit (or 8-bit) single-channel PNG.
fn decode_png16(bytes: &[u8]) -> Result<DecodedImage<u16>, String> {
    if let Some(problem) =
        crate::png_palette::palette_problem(Cursor::new(bytes)).map_err(|e| e.to_string())?
    {
        return Err(format!(
            "PNG after the 12-byte header does not decode: {problem}"
        ));
    }
    let reader = ImageReader::with_format(Cursor::new(bytes), ImageFormat::Png);
    let img = reader
        .decode()
        .map_err(|e| format!("PNG after the 12-byte header does not decode: {e}"))?;
    let (width, height) = (img.width(), img.height());
    let pixels = match img {
        DynamicImage::ImageLuma16(g) => g.into_raw(),
        DynamicImage::ImageLuma8(g) => g.into_raw().into_iter().map(u16::from).collect(),
        other => {
            return Err(format!(
                "PNG is {:?}; expected 16-bit single-channel grey",
                other.color()
            ))
        }
    };
    Ok(DecodedImage {
        width,
        height,
        pixels,
    })
}

/// Depth in millimetres (0 = no reading) from a compressedDepth image: 16UC1 as is, 32FC1
/// dequantised ([`inverse_depth_m`]) and rounded to the nearest mm.
///
/// # Errors
/// [`BagError::Image`] naming the `format` found, for an unknown format, data no longer than the
/// header, or a PNG/RVL stream that does not decode.
pub fn compressed_depth_to_mm(img: &CompressedImage) -> Result<DecodedImage<u16>, BagError> {
    let err = |reason: String| BagError::Image {
        encoding: img.format.clone(),
        reason,
    };
    let (encoding, codec) = parse_format(&img.format).map_err(err)?;
    if img.data.len() <= CONFIG_HEADER_BYTES {
        return Err(err(format!(
            "{} data bytes; expected a {CONFIG_HEADER_BYTES}-byte ConfigHeader and an image",
            img.data.len()
        )));
    }
    let f = |i: usize| {
        f32::from_le_bytes([
            img.data[i],
            img.data[i + 1],
            img.data[i + 2],
            img.data[i + 3],
        ])
    };
    let (a, b) = (f(4), f(8));
    let body = &img.data[CONFIG_HEADER_BYTES..];
    let mut d = match codec {
        DepthCodec::Png => decode_png16(body),
        DepthCodec::Rvl => decode_rvl(body),
    }
    .map_err(err)?;
    if encoding == DepthEncoding::Metres32 {
        if !(a.is_finite() && b.is_finite()) {
            return Err(err(format!(
                "ConfigHeader depthQuantA = {a}, depthQuantB = {b}; expected finite values"
            )));
        }
        for p in &mut d.pixels {
            *p = metres_to_mm(inverse_depth_m(*p, a, b));
        }
    }
    Ok(d)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header(a: f32, b: f32) -> Vec<u8> {
        let mut h = 0i32.to_le_bytes().to_vec(); // INV_DEPTH
        h.extend_from_slice(&a.to_le_bytes());
        h.extend_from_slice(&b.to_le_bytes());
        h
    }

    fn png16(width: u32, height: u32, px: &[u16]) -> Vec<u8> {
        let img = image::ImageBuffer::<image::Luma<u16>, _>::from_raw(width, height, px.to_vec())
            .unwrap();
        let mut out = Vec::new();
        img.write_to(&mut Cursor::new(&mut out), ImageFormat::Png)
            .unwrap();
        out
    }

    fn msg(format: &str, data: Vec<u8>) -> CompressedImage {
        CompressedImage {
            format: format.into(),
            data,
            ..Default::default()
        }
    }

    #[test]
    fn formats_parse_as_the_transport_reads_them() {
        use DepthCodec::*;
        use DepthEncoding::*;
        let p = |f: &str| parse_format(f);
        assert_eq!(p("16UC1; compressedDepth png"), Ok((Mm16, Png)));
        assert_eq!(p("32FC1; compressedDepth png"), Ok((Metres32, Png)));
        assert_eq!(p("16UC1; compressedDepth rvl"), Ok((Mm16, Rvl)));
        assert_eq!(p("16UC1; compressedDepth"), Ok((Mm16, Png)));
        assert_eq!(p("16UC1"), Ok((Mm16, Png)));
        let e = p("16UC1; compressedDepth zstd").unwrap_err();
        assert!(e.contains("codec") && e.contains("expected"), "{e}");
        let e = compressed_depth_to_mm(&msg("16UC1; compressedDepth zstd", vec![0; 20]))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("\"16UC1; compressedDepth zstd\": unknown compressedDepth codec"),
            "{e}"
        );
        let e = p("8UC3; compressedDepth png").unwrap_err();
        assert!(e.contains("\"8UC3\""), "{e}");
    }

    #[test]
    fn millimetres_come_back_from_a_16uc1_png() {
        let mut data = header(0.0, 0.0);
        data.extend(png16(3, 1, &[0, 1000, 65535]));
        let d = compressed_depth_to_mm(&msg("16UC1; compressedDepth png", data)).unwrap();
        assert_eq!((d.width, d.height), (3, 1));
        assert_eq!(d.pixels, vec![0, 1000, 65535]);
    }

    #[test]
    fn quantised_inverse_depth_decodes_to_the_formula() {
        // The encoder's defaults: depth_quantization z0 = 100, depth_max = 10 m:
        // A = z0 (z0 + 1) = 10100, B = 1 − A / depth_max = −1009.
        let (a, b) = (10100.0f32, -1009.0f32);
        // q = 11109: depth = 10100 / (11109 + 1009) = 10100 / 12118 = 0.833471... m → 833 mm.
        // q = 6059: 10100 / 7068 = 1.428975... m → 1429 mm. q = 0: no reading.
        assert!((inverse_depth_m(11109, a, b) - 10100.0 / 12118.0).abs() < 1e-6);
        assert!(inverse_depth_m(0, a, b).is_nan());
        let mut data = header(a, b);
        data.extend(png16(3, 1, &[11109, 0, 6059]));
        let d = compressed_depth_to_mm(&msg("32FC1; compressedDepth png", data)).unwrap();
        assert_eq!(d.pixels, vec![833, 0, 1429]);
    }

    #[test]
    fn rvl_decodes_a_hand_made_stream() {
        // Pixels [0, 0, 5, 7]: zeros 2, non-zeros 2, deltas 5 and 2 → zigzag 10 and 4.
        // VLE nibbles: 2 | 2 | 10 = 0b1010 → (2 | more) then 1 | 4 → 0x2, 0x2, 0xA, 0x1, 0x4,
        // padded: one word 0x22A14000, little-endian bytes 00 40 A1 22.
        let mut data = header(0.0, 0.0);
        data.extend(4u32.to_le_bytes());
        data.extend(1u32.to_le_bytes());
        data.extend([0x00, 0x40, 0xA1, 0x22]);
        let d = compressed_depth_to_mm(&msg("16UC1; compressedDepth rvl", data.clone())).unwrap();
        assert_eq!(d.pixels, vec![0, 0, 5, 7]);
        // Claiming more pixels than the words hold is an error, not a panic.
        data[CONFIG_HEADER_BYTES..CONFIG_HEADER_BYTES + 4].copy_from_slice(&20u32.to_le_bytes());
        let e = compressed_depth_to_mm(&msg("16UC1; compressedDepth rvl", data))
            .unwrap_err()
            .to_string();
        assert!(e.contains("RVL"), "{e}");
    }

    #[test]
    fn bad_data_is_an_error_naming_the_format() {
        let e = compressed_depth_to_mm(&msg("16UC1; compressedDepth png", vec![0; 12]))
            .unwrap_err()
            .to_string();
        assert!(e.contains("16UC1; compressedDepth png") && e.contains("12 data bytes"));
        let mut data = header(0.0, 0.0);
        data.extend([1, 2, 3, 4]);
        let e = compressed_depth_to_mm(&msg("16UC1; compressedDepth png", data))
            .unwrap_err()
            .to_string();
        assert!(e.contains("PNG"), "{e}");
        let mut data = header(0.0, 0.0);
        let rgb = image::RgbImage::from_raw(1, 1, vec![1, 2, 3]).unwrap();
        let mut png = Vec::new();
        rgb.write_to(&mut Cursor::new(&mut png), ImageFormat::Png)
            .unwrap();
        data.extend(png);
        let e = compressed_depth_to_mm(&msg("16UC1; compressedDepth png", data))
            .unwrap_err()
            .to_string();
        assert!(e.contains("expected 16-bit single-channel grey"), "{e}");
    }

    #[test]
    fn a_png_palette_of_ragged_length_is_an_error_not_a_panic() {
        let mut data = header(0.0, 0.0);
        data.extend(crate::png_palette::tests::indexed_png(&[1, 2, 3, 4]));
        let e = compressed_depth_to_mm(&msg("16UC1; compressedDepth png", data))
            .unwrap_err()
            .to_string();
        assert!(e.contains("PLTE chunk is 4 bytes"), "{e}");
    }
}
