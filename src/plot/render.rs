//! A figure on any plotters backend, rendered as an SVG document and as PNG bytes, and written
//! atomically.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::error::{PlotError, Result};

/// What drawing on a backend gives: plotters' errors are generic over the backend, so they are
/// kept as text (and become [`PlotError::Draw`] with the figure's name).
pub(crate) type Drawn = std::result::Result<(), String>;

/// An error's text, for [`Drawn`].
pub(crate) fn s(e: impl std::fmt::Display) -> String {
    e.to_string()
}

/// A figure that can be drawn on any plotters backend.
pub(crate) trait Figure {
    /// Width and height, pixels.
    fn size(&self) -> (u32, u32);
    /// Draws the whole figure into `root`.
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Drawn;
}

/// Writes `figure` into `dir` as `<stem>.svg` and `<stem>.png`.
///
/// # Errors
/// [`PlotError`] when drawing, encoding or a write fails.
pub(crate) fn render(figure: &impl Figure, dir: &Path, stem: &str) -> Result<()> {
    let svg = svg_of(figure, stem)?;
    write_atomically(&dir.join(format!("{stem}.svg")), svg.as_bytes())?;
    let png = png_of(figure, stem)?;
    write_atomically(&dir.join(format!("{stem}.png")), &png)
}

/// Writes `figure` to `path`: SVG for a `.svg` path, PNG for any other.
///
/// # Errors
/// [`PlotError`] when drawing, encoding or the write fails.
pub(crate) fn render_to(figure: &impl Figure, path: &Path) -> Result<()> {
    let name = path.display().to_string();
    if path.extension().is_some_and(|e| e == "svg") {
        write_atomically(path, svg_of(figure, &name)?.as_bytes())
    } else {
        write_atomically(path, &png_of(figure, &name)?)
    }
}

/// Writes `bytes` to `path` through a temporary sibling and a rename
/// ([`crate::output::save_atomically_with`]).
fn write_atomically(path: &Path, bytes: &[u8]) -> Result<()> {
    let io = |path: &Path, source| PlotError::Io {
        path: path.to_path_buf(),
        source,
    };
    crate::output::save_atomically_with(
        path,
        |tmp| std::fs::write(tmp, bytes).map_err(|e| io(tmp, e)),
        io,
    )
}

fn draw_error(name: &str) -> impl Fn(String) -> PlotError + '_ {
    move |reason| PlotError::Draw {
        name: name.to_owned(),
        reason,
    }
}

/// The figure as an SVG document.
fn svg_of(figure: &impl Figure, name: &str) -> Result<String> {
    let fail = draw_error(name);
    let (w, h) = figure.size();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
        figure.draw(&root).map_err(&fail)?;
        root.present().map_err(|e| fail(s(e)))?;
    }
    Ok(svg)
}

/// The figure as PNG bytes.
fn png_of(figure: &impl Figure, name: &str) -> Result<Vec<u8>> {
    let fail = draw_error(name);
    let (w, h) = figure.size();
    let mut rgb = vec![255u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        figure.draw(&root).map_err(&fail)?;
        root.present().map_err(|e| fail(s(e)))?;
    }
    encode_png(&rgb, w, h).map_err(|source| PlotError::Encode {
        name: name.to_owned(),
        source,
    })
}

fn encode_png(rgb: &[u8], w: u32, h: u32) -> std::result::Result<Vec<u8>, png::EncodingError> {
    let mut out = Vec::new();
    {
        let mut encoder = png::Encoder::new(&mut out, w, h);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder.write_header()?;
        writer.write_image_data(rgb)?;
        writer.finish()?;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A white figure of 20 × 10 pixels.
    struct Blank;

    impl Figure for Blank {
        fn size(&self) -> (u32, u32) {
            (20, 10)
        }

        fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Drawn {
            root.fill(&WHITE).map_err(s)
        }
    }

    /// A figure whose drawing fails.
    struct Broken;

    impl Figure for Broken {
        fn size(&self) -> (u32, u32) {
            (20, 10)
        }

        fn draw<DB: DrawingBackend>(&self, _: &DrawingArea<DB, Shift>) -> Drawn {
            Err("no ink".into())
        }
    }

    #[test]
    fn a_figure_is_written_as_svg_and_png_of_its_size() {
        let dir = tempfile::tempdir().expect("tempdir");
        render(&Blank, dir.path(), "blank").expect("renders");
        let svg = std::fs::read_to_string(dir.path().join("blank.svg")).expect("svg");
        assert!(svg.contains("<svg") && svg.contains("width=\"20\""));
        let png = std::fs::read(dir.path().join("blank.png")).expect("png");
        assert_eq!(&png[1..4], b"PNG");
        // The IHDR chunk: width and height, big-endian, at bytes 16..24.
        assert_eq!(png[16..24], [0, 0, 0, 20, 0, 0, 0, 10]);
        render_to(&Blank, &dir.path().join("one.svg")).expect("svg by extension");
        assert!(
            std::fs::read_to_string(dir.path().join("one.svg"))
                .expect("svg")
                .contains("<svg")
        );
        render_to(&Blank, &dir.path().join("one.img")).expect("png otherwise");
        assert_eq!(
            &std::fs::read(dir.path().join("one.img")).expect("png")[1..4],
            b"PNG"
        );
    }

    #[test]
    fn a_failed_draw_names_the_figure_and_writes_nothing() {
        let dir = tempfile::tempdir().expect("tempdir");
        match render(&Broken, dir.path(), "broken") {
            Err(PlotError::Draw { name, reason }) => {
                assert_eq!(name, "broken");
                assert_eq!(reason, "no ink");
            }
            other => panic!("expected Draw, got {other:?}"),
        }
        assert_eq!(std::fs::read_dir(dir.path()).expect("list").count(), 0);
    }

    #[test]
    fn a_missing_directory_is_an_io_error_naming_the_file() {
        let dir = tempfile::tempdir().expect("tempdir");
        let missing = dir.path().join("missing");
        match render(&Blank, &missing, "blank") {
            Err(PlotError::Io { path, source }) => {
                assert!(path.starts_with(&missing), "{}", path.display());
                assert_eq!(source.kind(), std::io::ErrorKind::NotFound);
            }
            other => panic!("expected Io, got {other:?}"),
        }
    }
}
