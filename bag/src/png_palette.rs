//! A PNG's palette checked before the `png` crate decodes it.
//!
//! png 0.18.1 accepts a `PLTE` chunk of any length from 3 to 768 bytes, and its palette
//! expansion (used by `image` for every indexed PNG) slices the last entry as 3 bytes: a `PLTE`
//! chunk whose length is not a whole number of 3-byte entries panics ("range end index 3 out of
//! range for slice of length 2"), found by fuzzing `guider perceive --rgb` (docs/reliability.md,
//! "Fuzzing"; image-rs/image-png issue 694). [`palette_problem`] walks the chunk headers and
//! names such a chunk, so that every PNG reader of this crate refuses the file first.

use std::io::{Read, Seek, SeekFrom};

/// The 8-byte PNG signature.
const SIGNATURE: &[u8; 8] = b"\x89PNG\r\n\x1a\n";

/// What is wrong with the palette of the PNG `source` holds (read from its start), or `None` when
/// nothing is: every `PLTE` chunk must be a whole number of 3-byte RGB entries. Data that is not
/// a PNG, and a PNG cut short, are `None` (the decoder reports those). Only the chunk headers are
/// read; the reader is left anywhere.
///
/// # Errors
/// An I/O error of `source`.
pub(crate) fn palette_problem<R: Read + Seek>(mut source: R) -> std::io::Result<Option<String>> {
    let mut signature = [0u8; 8];
    if !read_full(&mut source, &mut signature)? || &signature != SIGNATURE {
        return Ok(None);
    }
    // Each chunk: length (u32, big-endian), type, data, CRC.
    let mut header = [0u8; 8];
    while read_full(&mut source, &mut header)? {
        let len = u32::from_be_bytes([header[0], header[1], header[2], header[3]]);
        match &header[4..] {
            b"PLTE" if len % 3 != 0 => {
                return Ok(Some(format!(
                    "its PLTE chunk is {len} bytes, not a whole number of 3-byte palette entries"
                )))
            }
            b"IEND" => break,
            _ => {
                source.seek(SeekFrom::Current(i64::from(len) + 4))?;
            }
        }
    }
    Ok(None)
}

/// Fills `buf` from `source`: `false` when the data ends first.
fn read_full<R: Read>(source: &mut R, buf: &mut [u8]) -> std::io::Result<bool> {
    let mut filled = 0;
    while filled < buf.len() {
        match source.read(&mut buf[filled..]) {
            Ok(0) => return Ok(false),
            Ok(n) => filled += n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(true)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use std::io::Cursor;

    /// One PNG chunk: length, type, data, CRC.
    fn chunk(kind: &[u8; 4], data: &[u8]) -> Vec<u8> {
        let mut c = (data.len() as u32).to_be_bytes().to_vec();
        c.extend_from_slice(kind);
        c.extend_from_slice(data);
        let mut crc = crc32fast::Hasher::new();
        crc.update(kind);
        crc.update(data);
        c.extend(crc.finalize().to_be_bytes());
        c
    }

    /// A 2 × 1 indexed PNG (8 bits per pixel, pixels 0 and 1) whose `PLTE` chunk holds
    /// `palette`; its CRCs are right.
    pub(crate) fn indexed_png(palette: &[u8]) -> Vec<u8> {
        let mut png = SIGNATURE.to_vec();
        let mut ihdr = 2u32.to_be_bytes().to_vec();
        ihdr.extend(1u32.to_be_bytes());
        ihdr.extend([8, 3, 0, 0, 0]);
        png.extend(chunk(b"IHDR", &ihdr));
        png.extend(chunk(b"PLTE", palette));
        // zlib stream of the one row: filter 0, pixels 0 and 1 (stored, no compression).
        let row = [0u8, 0, 1];
        let mut idat = vec![0x78, 0x01, 0x01, 3, 0, !3u8, 0xff];
        idat.extend(row);
        let (mut a, mut b) = (1u32, 0u32);
        for x in row {
            a = (a + u32::from(x)) % 65521;
            b = (b + a) % 65521;
        }
        idat.extend(((b << 16) | a).to_be_bytes());
        png.extend(chunk(b"IDAT", &idat));
        png.extend(chunk(b"IEND", b""));
        png
    }

    #[test]
    fn whole_palettes_pass_and_ragged_ones_are_named() {
        for entries in [1, 2, 256] {
            let png = indexed_png(&vec![7; 3 * entries]);
            assert_eq!(palette_problem(Cursor::new(&png)).unwrap(), None);
        }
        for len in [4, 5, 41, 767] {
            let png = indexed_png(&vec![7; len]);
            assert_eq!(
                palette_problem(Cursor::new(&png)).unwrap(),
                Some(format!(
                    "its PLTE chunk is {len} bytes, not a whole number of 3-byte palette entries"
                ))
            );
        }
    }

    #[test]
    fn other_data_and_cut_pngs_are_left_to_the_decoder() {
        assert_eq!(palette_problem(Cursor::new(b"")).unwrap(), None);
        assert_eq!(
            palette_problem(Cursor::new(b"\xff\xd8\xff\xe0JFIF")).unwrap(),
            None
        );
        let png = indexed_png(&[1, 2, 3, 4]);
        // Cut inside the IHDR chunk, and before the PLTE chunk's type.
        for cut in [8, 20, 33, 36] {
            assert_eq!(
                palette_problem(Cursor::new(&png[..cut])).unwrap(),
                None,
                "{cut}"
            );
        }
        // A chunk length past the end of the data.
        let mut long = png.clone();
        long[8..12].copy_from_slice(&u32::MAX.to_be_bytes());
        assert_eq!(palette_problem(Cursor::new(&long)).unwrap(), None);
    }
}
