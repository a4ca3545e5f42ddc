//! RGB pixels out of a `sensor_msgs/CompressedImage` holding a PNG or JPEG (as
//! `compressed_image_transport` writes them; the `format` string may be `png`, `jpeg` or
//! `"bgr8; jpeg compressed bgr8"`). The container is recognised from the bytes themselves.

use std::io::Cursor;

use image::{ImageFormat, ImageReader};

use crate::error::BagError;
use crate::image_decode::DecodedImage;
use crate::msgs::sensor_msgs::CompressedImage;

/// Decodes a PNG or JPEG compressed image to 8-bit RGB (grey is replicated, alpha dropped,
/// 16-bit samples scaled to 8 bits).
///
/// # Errors
/// [`BagError::Image`] naming the `format` found when it is `compressedDepth` (the depth
/// transport: [`crate::compressed_depth`] reads it), when the bytes are neither PNG nor JPEG, or when they do not decode.
pub fn compressed_to_rgb8(img: &CompressedImage) -> Result<DecodedImage<[u8; 3]>, BagError> {
    let err = |reason: String| BagError::Image {
        encoding: img.format.clone(),
        reason,
    };
    if img.format.to_ascii_lowercase().contains("compresseddepth") {
        return Err(err(
            "a compressedDepth image is depth (read on the depth topic); expected png or jpeg colour".into(),
        ));
    }
    let reader = ImageReader::new(Cursor::new(&img.data))
        .with_guessed_format()
        .map_err(|e| err(e.to_string()))?;
    match reader.format() {
        Some(ImageFormat::Png | ImageFormat::Jpeg) => {}
        other => {
            let head: Vec<String> = img
                .data
                .iter()
                .take(4)
                .map(|b| format!("{b:02x}"))
                .collect();
            return Err(err(format!(
                "data is not PNG or JPEG (detected {other:?}, first bytes {}); expected png or jpeg",
                head.join(" ")
            )));
        }
    }
    if let Some(problem) = crate::png_palette::palette_problem(Cursor::new(&img.data))
        .map_err(|e| err(e.to_string()))?
    {
        return Err(err(format!("decoding failed: {problem}")));
    }
    let decoded = reader
        .decode()
        .map_err(|e| err(format!("decoding failed: {e}")))?
        .to_rgb8();
    let (width, height) = decoded.dimensions();
    let pixels = decoded.pixels().map(|p| p.0).collect();
    Ok(DecodedImage {
        width,
        height,
        pixels,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_indexed_png_with_a_ragged_palette_is_an_error_not_a_panic() {
        let mut img = CompressedImage {
            format: "png".into(),
            data: crate::png_palette::tests::indexed_png(&[9, 8, 7, 1, 2, 3]),
            ..Default::default()
        };
        assert_eq!(
            compressed_to_rgb8(&img).unwrap().pixels,
            vec![[9, 8, 7], [1, 2, 3]]
        );
        img.data = crate::png_palette::tests::indexed_png(&[9, 8, 7, 1]);
        let e = compressed_to_rgb8(&img).unwrap_err().to_string();
        assert!(e.contains("PLTE chunk is 4 bytes"), "{e}");
    }
}
