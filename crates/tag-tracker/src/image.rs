//! Grey images and their files: PNG (feature `png`), PGM (binary and ASCII) and JPEG in; PNG
//! (feature `png`) and PGM out.

use std::path::Path;

use crate::error::{Result, TagError, io_err};

const MAX_DIMENSION: u32 = GrayImage::MAX_DIMENSION;

/// An 8-bit grey image, row-major, `width × height` bytes, no padding.
///
/// Pixel (x, y) covers the square [x − ½, x + ½] × [y − ½, y + ½] in image coordinates: the
/// OpenCV convention (pixel centres at integers), which every coordinate of this crate uses.
#[derive(Clone, PartialEq, Eq)]
pub struct GrayImage {
    width: u32,
    height: u32,
    data: Vec<u8>,
}

impl std::fmt::Debug for GrayImage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "GrayImage({}×{})", self.width, self.height)
    }
}

impl GrayImage {
    /// The largest width or height of an image, px (a 16k frame; a larger header in a file is
    /// garbage).
    pub const MAX_DIMENSION: u32 = 16_384;

    /// An image from its pixels.
    ///
    /// # Errors
    /// [`TagError::ImageSize`] for a zero or too large size or a buffer of the wrong length.
    pub fn new(width: u32, height: u32, data: Vec<u8>) -> Result<Self> {
        let bad = |reason| TagError::ImageSize {
            width,
            height,
            len: data.len(),
            reason,
        };
        if width == 0 || height == 0 {
            return Err(bad("an image needs at least one pixel"));
        }
        if width > MAX_DIMENSION || height > MAX_DIMENSION {
            return Err(bad("larger than 16384 px on a side"));
        }
        if data.len() != width as usize * height as usize {
            return Err(bad("the buffer is not width × height bytes"));
        }
        Ok(Self {
            width,
            height,
            data,
        })
    }

    /// An image of one grey level.
    ///
    /// # Errors
    /// As [`GrayImage::new`].
    pub fn filled(width: u32, height: u32, level: u8) -> Result<Self> {
        Self::new(width, height, vec![level; width as usize * height as usize])
    }

    /// Width, px.
    #[must_use]
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height, px.
    #[must_use]
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The pixels, row-major.
    #[must_use]
    pub fn data(&self) -> &[u8] {
        &self.data
    }

    /// The pixels, row-major, mutable.
    pub fn data_mut(&mut self) -> &mut [u8] {
        &mut self.data
    }

    /// The pixel at (x, y), if inside.
    #[must_use]
    pub fn get(&self, x: u32, y: u32) -> Option<u8> {
        (x < self.width && y < self.height)
            .then(|| self.data[y as usize * self.width as usize + x as usize])
    }

    /// Decodes PNG (any colour type and depth, turned to 8-bit luma; feature `png`), PGM (P5
    /// with maxval ≤ 65535, P2) or baseline/progressive JPEG, recognised by their first bytes.
    ///
    /// # Errors
    /// [`TagError::Image`] for bytes that are none of these or do not decode (truncated,
    /// corrupted), and for PNG bytes when the feature `png` is off; [`TagError::ImageSize`] for a
    /// zero or too large size.
    pub fn decode(bytes: &[u8], what: &str) -> Result<Self> {
        let err = |reason: String| TagError::Image {
            what: what.to_owned(),
            reason,
        };
        if bytes.starts_with(PNG_MAGIC) {
            decode_png(bytes).map_err(err)
        } else if bytes.starts_with(&[0xFF, 0xD8]) {
            decode_jpeg(bytes).map_err(err)
        } else if bytes.starts_with(b"P5") || bytes.starts_with(b"P2") {
            decode_pgm(bytes).map_err(err)
        } else if bytes.is_empty() {
            Err(err("empty file".into()))
        } else {
            Err(err("not a PNG, PGM or JPEG file".into()))
        }
    }

    /// Reads and decodes an image file.
    ///
    /// # Errors
    /// [`TagError::Io`], or as [`GrayImage::decode`].
    pub fn open(path: &Path) -> Result<Self> {
        let bytes = std::fs::read(path).map_err(io_err(path))?;
        Self::decode(&bytes, &path.display().to_string())
    }

    /// The image as an 8-bit grey PNG (feature `png`).
    #[cfg(feature = "png")]
    #[must_use]
    pub fn to_png(&self) -> Vec<u8> {
        let mut out = Vec::new();
        {
            let mut enc = png::Encoder::new(&mut out, self.width, self.height);
            enc.set_color(png::ColorType::Grayscale);
            enc.set_depth(png::BitDepth::Eight);
            // Writing into a Vec cannot fail for a well-formed image (sizes checked at construction).
            let mut w = enc.write_header().expect("PNG header of a checked size");
            w.write_image_data(&self.data)
                .expect("PNG data of a checked size");
        }
        out
    }

    /// The image as a binary PGM (P5).
    #[must_use]
    pub fn to_pgm(&self) -> Vec<u8> {
        let mut out = format!("P5\n{} {}\n255\n", self.width, self.height).into_bytes();
        out.extend_from_slice(&self.data);
        out
    }

    /// Writes the image as PNG, or PGM when the path ends in `.pgm`.
    ///
    /// # Errors
    /// [`TagError::Io`]; [`TagError::Image`] for a path that does not end in `.pgm` when the
    /// feature `png` is off.
    pub fn save(&self, path: &Path) -> Result<()> {
        let bytes = if path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("pgm"))
        {
            self.to_pgm()
        } else {
            self.encode_png(path)?
        };
        std::fs::write(path, bytes).map_err(io_err(path))
    }

    #[cfg(feature = "png")]
    #[allow(clippy::unnecessary_wraps)] // the same signature as without the feature
    fn encode_png(&self, _path: &Path) -> Result<Vec<u8>> {
        Ok(self.to_png())
    }

    #[cfg(not(feature = "png"))]
    fn encode_png(&self, path: &Path) -> Result<Vec<u8>> {
        Err(TagError::Image {
            what: path.display().to_string(),
            reason: NO_PNG.into(),
        })
    }
}

const PNG_MAGIC: &[u8] = b"\x89PNG\r\n\x1a\n";

#[cfg(not(feature = "png"))]
const NO_PNG: &str = "PNG files need tag-tracker's feature `png` (this build has none); PGM and JPEG read without it";

type Decoded = std::result::Result<GrayImage, String>;

fn checked(width: u32, height: u32, data: Vec<u8>) -> Decoded {
    GrayImage::new(width, height, data).map_err(|e| e.to_string())
}

#[cfg(feature = "png")]
fn luma(r: u8, g: u8, b: u8) -> u8 {
    // ITU-R BT.601, as OpenCV's cvtColor and the usual decoders.
    ((299 * u32::from(r) + 587 * u32::from(g) + 114 * u32::from(b) + 500) / 1000) as u8
}

#[cfg(not(feature = "png"))]
fn decode_png(_bytes: &[u8]) -> Decoded {
    Err(NO_PNG.into())
}

#[cfg(feature = "png")]
fn decode_png(bytes: &[u8]) -> Decoded {
    let mut dec =
        png::Decoder::new_with_limits(std::io::Cursor::new(bytes), png::Limits { bytes: 1 << 28 });
    dec.set_transformations(png::Transformations::EXPAND | png::Transformations::STRIP_16);
    let mut reader = dec.read_info().map_err(|e| e.to_string())?;
    let (w, h) = (reader.info().width, reader.info().height);
    if w == 0 || h == 0 || w > MAX_DIMENSION || h > MAX_DIMENSION {
        return Err(format!("size {w}×{h} out of range"));
    }
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).map_err(|e| e.to_string())?;
    let buf = &buf[..info.buffer_size()];
    let n = w as usize * h as usize;
    let channels = info.color_type.samples();
    if info.bit_depth != png::BitDepth::Eight || buf.len() < n * channels {
        return Err("unexpected PNG layout after expansion".into());
    }
    let line = info.line_size;
    let mut data = Vec::with_capacity(n);
    for y in 0..h as usize {
        let row = &buf[y * line..y * line + w as usize * channels];
        for px in row.chunks_exact(channels) {
            data.push(match info.color_type {
                png::ColorType::Grayscale | png::ColorType::GrayscaleAlpha => px[0],
                _ => luma(px[0], px[1], px[2]),
            });
        }
    }
    checked(w, h, data)
}

fn decode_jpeg(bytes: &[u8]) -> Decoded {
    use zune_jpeg::zune_core::{colorspace::ColorSpace, options::DecoderOptions};
    let opts = DecoderOptions::default()
        .jpeg_set_out_colorspace(ColorSpace::Luma)
        .set_max_width(MAX_DIMENSION as usize)
        .set_max_height(MAX_DIMENSION as usize);
    let mut dec = zune_jpeg::JpegDecoder::new_with_options(bytes, opts);
    let data = dec.decode().map_err(|e| format!("{e:?}"))?;
    let info = dec.info().ok_or("no JPEG header")?;
    let (w, h) = (u32::from(info.width), u32::from(info.height));
    if data.len() != w as usize * h as usize {
        return Err(format!("decoded {} bytes for {w}×{h} luma", data.len()));
    }
    checked(w, h, data)
}

/// Reads the next whitespace-separated token of a PNM header, skipping `#` comments.
fn pnm_token<'a>(bytes: &'a [u8], pos: &mut usize) -> std::result::Result<&'a [u8], String> {
    loop {
        while *pos < bytes.len() && bytes[*pos].is_ascii_whitespace() {
            *pos += 1;
        }
        if *pos < bytes.len() && bytes[*pos] == b'#' {
            while *pos < bytes.len() && bytes[*pos] != b'\n' {
                *pos += 1;
            }
        } else {
            break;
        }
    }
    let start = *pos;
    while *pos < bytes.len() && !bytes[*pos].is_ascii_whitespace() {
        *pos += 1;
    }
    if start == *pos {
        return Err("truncated PGM header".into());
    }
    Ok(&bytes[start..*pos])
}

fn pnm_number(bytes: &[u8], pos: &mut usize, what: &str) -> std::result::Result<u32, String> {
    let t = pnm_token(bytes, pos)?;
    std::str::from_utf8(t)
        .ok()
        .and_then(|s| s.parse::<u32>().ok())
        .ok_or_else(|| format!("PGM {what} is not a number"))
}

fn decode_pgm(bytes: &[u8]) -> Decoded {
    let ascii = bytes.starts_with(b"P2");
    let mut pos = 2;
    let w = pnm_number(bytes, &mut pos, "width")?;
    let h = pnm_number(bytes, &mut pos, "height")?;
    let maxval = pnm_number(bytes, &mut pos, "maxval")?;
    if w == 0 || h == 0 || w > MAX_DIMENSION || h > MAX_DIMENSION {
        return Err(format!("size {w}×{h} out of range"));
    }
    if maxval == 0 || maxval > 65_535 {
        return Err(format!("maxval {maxval} out of 1..=65535"));
    }
    let n = w as usize * h as usize;
    let scale = |v: u32| -> std::result::Result<u8, String> {
        if v > maxval {
            return Err(format!("sample {v} above maxval {maxval}"));
        }
        Ok(((v * 255 + maxval / 2) / maxval) as u8)
    };
    let mut data = Vec::with_capacity(n);
    if ascii {
        for _ in 0..n {
            let v = pnm_number(bytes, &mut pos, "sample")?;
            data.push(scale(v)?);
        }
    } else {
        pos += 1; // the single whitespace after maxval
        let wide = maxval > 255;
        let need = n * if wide { 2 } else { 1 };
        let body = bytes.get(pos..).unwrap_or(&[]);
        if body.len() < need {
            return Err(format!(
                "truncated PGM: {} of {need} pixel bytes",
                body.len()
            ));
        }
        if wide {
            for c in body[..need].chunks_exact(2) {
                data.push(scale(u32::from(u16::from_be_bytes([c[0], c[1]])))?);
            }
        } else if maxval == 255 {
            data.extend_from_slice(&body[..n]);
        } else {
            for &v in &body[..n] {
                data.push(scale(u32::from(v))?);
            }
        }
    }
    checked(w, h, data)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> GrayImage {
        let data = (0..12 * 7).map(|i| (i * 3 % 256) as u8).collect();
        GrayImage::new(12, 7, data).unwrap()
    }

    #[test]
    fn pgm_round_trips() {
        let im = sample();
        assert_eq!(GrayImage::decode(&im.to_pgm(), "pgm").unwrap(), im);
    }

    #[cfg(feature = "png")]
    #[test]
    fn png_round_trips_and_truncated_png_is_a_typed_error() {
        let im = sample();
        let png = im.to_png();
        assert_eq!(GrayImage::decode(&png, "png").unwrap(), im);
        assert!(matches!(
            GrayImage::decode(&png[..png.len() / 2], "t"),
            Err(TagError::Image { .. })
        ));
    }

    #[cfg(not(feature = "png"))]
    #[test]
    fn png_without_the_feature_is_a_typed_error_naming_it() {
        let e = GrayImage::decode(b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR", "f.png").unwrap_err();
        assert!(
            matches!(&e, TagError::Image { what, reason } if what == "f.png" && reason.contains("`png`")),
            "{e}"
        );
        let dir = std::env::temp_dir().join(format!("tag-tracker-no-png-{}", std::process::id()));
        let e = sample().save(&dir.join("x.png")).unwrap_err();
        assert!(
            matches!(&e, TagError::Image { reason, .. } if reason.contains("`png`")),
            "{e}"
        );
    }

    #[test]
    fn ascii_pgm_with_comments_and_maxval() {
        let im = GrayImage::decode(b"P2\n# c\n2 1\n15\n0 15\n", "p2").unwrap();
        assert_eq!(im.data(), &[0, 255]);
    }

    #[test]
    fn bad_images_are_typed_errors() {
        assert!(matches!(
            GrayImage::decode(b"", "e"),
            Err(TagError::Image { .. })
        ));
        assert!(matches!(
            GrayImage::decode(b"hello", "g"),
            Err(TagError::Image { .. })
        ));
        let pgm = sample().to_pgm();
        assert!(matches!(
            GrayImage::decode(&pgm[..pgm.len() - 1], "t"),
            Err(TagError::Image { .. })
        ));
        assert!(matches!(
            GrayImage::decode(b"P5 0 0 255\n", "z"),
            Err(TagError::Image { .. })
        ));
        assert!(matches!(
            GrayImage::decode(&[0xFF, 0xD8, 0xFF, 0x00], "j"),
            Err(TagError::Image { .. })
        ));
        assert!(matches!(
            GrayImage::new(0, 5, vec![]),
            Err(TagError::ImageSize { .. })
        ));
        assert!(matches!(
            GrayImage::new(2, 2, vec![0; 3]),
            Err(TagError::ImageSize { .. })
        ));
    }
}
