//! Compressed images: PNG and JPEG decode to RGB; other data is refused with the format named.

use std::io::Cursor;

use guider_bag::compressed_to_rgb8;
use guider_bag::msgs::sensor_msgs::CompressedImage;
use image::{ImageFormat, Rgb, RgbImage};

fn encoded(format: ImageFormat) -> Vec<u8> {
    let img = RgbImage::from_fn(8, 4, |x, y| Rgb([(x * 30) as u8, (y * 60) as u8, 200]));
    let mut out = Cursor::new(Vec::new());
    img.write_to(&mut out, format).unwrap();
    out.into_inner()
}

#[test]
fn png_decodes_exactly() {
    let msg = CompressedImage {
        format: "bgr8; png compressed bgr8".into(),
        data: encoded(ImageFormat::Png),
        ..Default::default()
    };
    let out = compressed_to_rgb8(&msg).unwrap();
    assert_eq!((out.width, out.height), (8, 4));
    assert_eq!(out.pixels[0], [0, 0, 200]);
    assert_eq!(out.pixels[8 * 3 + 7], [210, 180, 200]);
}

#[test]
fn jpeg_decodes_approximately() {
    let msg = CompressedImage {
        format: "jpeg".into(),
        data: encoded(ImageFormat::Jpeg),
        ..Default::default()
    };
    let out = compressed_to_rgb8(&msg).unwrap();
    assert_eq!((out.width, out.height), (8, 4));
    let [r, g, b] = out.pixels[8 * 3 + 7];
    // JPEG is lossy: within a few levels of (210, 180, 200).
    assert!(
        r.abs_diff(210) < 20 && g.abs_diff(180) < 20 && b.abs_diff(200) < 20,
        "{r} {g} {b}"
    );
}

#[test]
fn other_data_is_refused_naming_the_format() {
    let msg = CompressedImage {
        format: "webp".into(),
        data: vec![1, 2, 3, 4, 5],
        ..Default::default()
    };
    let e = compressed_to_rgb8(&msg).unwrap_err().to_string();
    assert!(e.contains("\"webp\"") && e.contains("01 02 03 04"), "{e}");
    let msg = CompressedImage {
        format: "16UC1; compressedDepth png".into(),
        data: encoded(ImageFormat::Png),
        ..Default::default()
    };
    let e = compressed_to_rgb8(&msg).unwrap_err().to_string();
    assert!(e.contains("compressedDepth"), "{e}");
    let mut png = encoded(ImageFormat::Png);
    png.truncate(40);
    let msg = CompressedImage {
        format: "png".into(),
        data: png,
        ..Default::default()
    };
    let e = compressed_to_rgb8(&msg).unwrap_err().to_string();
    assert!(e.contains("decoding failed"), "{e}");
}
