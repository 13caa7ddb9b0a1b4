//! The formats of a figure: one drawing backend, [`FigureBackend`], that delegates to
//! plotters' bitmap backend (PNG), its SVG backend, or our PDF backend, so the drawing code
//! stays non-generic; and the atomic write of a figure with platoon's mark.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters_backend::{
    BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingErrorKind,
};

use super::pdf::{PdfBackend, PdfPage};
use super::{fonts, PlotError, FIGURE_SIZE, PNG_SOFTWARE, SVG_MARK};

/// The file format of the figures.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Format {
    #[default]
    Png,
    Svg,
    Pdf,
}

impl Format {
    pub const ALL: [Format; 3] = [Format::Png, Format::Svg, Format::Pdf];

    /// The extension, and the name of the format in `--format`.
    pub fn extension(self) -> &'static str {
        match self {
            Format::Png => "png",
            Format::Svg => "svg",
            Format::Pdf => "pdf",
        }
    }

    pub fn parse(s: &str) -> Option<Format> {
        Format::ALL.into_iter().find(|f| f.extension() == s)
    }

    /// The file name of a figure (`errors_x.png` of [`super::RUN_FIGURES`]) in this format.
    pub fn name(self, figure: &str) -> String {
        let stem = figure.strip_suffix(".png").unwrap_or(figure);
        format!("{stem}.{}", self.extension())
    }
}

/// The error of a [`FigureBackend`]: that of the backend it delegates to, as text.
#[derive(Debug)]
pub struct FigureBackendError(String);

impl std::fmt::Display for FigureBackendError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for FigureBackendError {}

/// A figure's drawing backend, by format.
pub enum FigureBackend<'a> {
    Bitmap(BitMapBackend<'a>),
    Svg(SVGBackend<'a>),
    Pdf(PdfBackend<'a>),
}

/// A drawing area of a figure, whatever its format.
pub type Area<'a> = DrawingArea<FigureBackend<'a>, Shift>;

fn lift<E: std::error::Error + Send + Sync>(
    e: DrawingErrorKind<E>,
) -> DrawingErrorKind<FigureBackendError> {
    match e {
        DrawingErrorKind::DrawingError(e) => {
            DrawingErrorKind::DrawingError(FigureBackendError(e.to_string()))
        }
        DrawingErrorKind::FontError(e) => DrawingErrorKind::FontError(e),
    }
}

macro_rules! delegate {
    ($self:ident, $b:ident => $call:expr) => {
        match $self {
            FigureBackend::Bitmap($b) => $call.map_err(lift),
            FigureBackend::Svg($b) => $call.map_err(lift),
            FigureBackend::Pdf($b) => $call.map_err(lift),
        }
    };
}

impl DrawingBackend for FigureBackend<'_> {
    type ErrorType = FigureBackendError;

    fn get_size(&self) -> (u32, u32) {
        match self {
            FigureBackend::Bitmap(b) => b.get_size(),
            FigureBackend::Svg(b) => b.get_size(),
            FigureBackend::Pdf(b) => b.get_size(),
        }
    }

    fn ensure_prepared(&mut self) -> Result<(), DrawingErrorKind<FigureBackendError>> {
        delegate!(self, b => b.ensure_prepared())
    }

    fn present(&mut self) -> Result<(), DrawingErrorKind<FigureBackendError>> {
        delegate!(self, b => b.present())
    }

    fn draw_pixel(
        &mut self,
        point: BackendCoord,
        color: BackendColor,
    ) -> Result<(), DrawingErrorKind<FigureBackendError>> {
        delegate!(self, b => b.draw_pixel(point, color))
    }

    fn draw_line<S: BackendStyle>(
        &mut self,
        from: BackendCoord,
        to: BackendCoord,
        style: &S,
    ) -> Result<(), DrawingErrorKind<FigureBackendError>> {
        delegate!(self, b => b.draw_line(from, to, style))
    }

    fn draw_rect<S: BackendStyle>(
        &mut self,
        upper_left: BackendCoord,
        bottom_right: BackendCoord,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<FigureBackendError>> {
        delegate!(self, b => b.draw_rect(upper_left, bottom_right, style, fill))
    }

    fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        style: &S,
    ) -> Result<(), DrawingErrorKind<FigureBackendError>> {
        delegate!(self, b => b.draw_path(path, style))
    }

    fn draw_circle<S: BackendStyle>(
        &mut self,
        center: BackendCoord,
        radius: u32,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<FigureBackendError>> {
        delegate!(self, b => b.draw_circle(center, radius, style, fill))
    }

    fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        vert: I,
        style: &S,
    ) -> Result<(), DrawingErrorKind<FigureBackendError>> {
        delegate!(self, b => b.fill_polygon(vert, style))
    }

    fn draw_text<TStyle: BackendTextStyle>(
        &mut self,
        text: &str,
        style: &TStyle,
        pos: BackendCoord,
    ) -> Result<(), DrawingErrorKind<FigureBackendError>> {
        delegate!(self, b => b.draw_text(text, style, pos))
    }

    fn estimate_text_size<TStyle: BackendTextStyle>(
        &self,
        text: &str,
        style: &TStyle,
    ) -> Result<(u32, u32), DrawingErrorKind<FigureBackendError>> {
        delegate!(self, b => b.estimate_text_size(text, style))
    }

    fn blit_bitmap(
        &mut self,
        pos: BackendCoord,
        size: (u32, u32),
        src: &[u8],
    ) -> Result<(), DrawingErrorKind<FigureBackendError>> {
        delegate!(self, b => b.blit_bitmap(pos, size, src))
    }
}

/// Renders `draw` on a white figure of [`FIGURE_SIZE`] in `format` and writes it as `path`
/// (through a temporary file beside it), with platoon's mark.
pub(crate) fn figure(
    path: &Path,
    format: Format,
    draw: impl FnOnce(&Area<'_>) -> Result<(), PlotError>,
) -> Result<(), PlotError> {
    fonts();
    let (w, h) = FIGURE_SIZE;
    let draw_error = |e: String| PlotError::Draw {
        figure: path.display().to_string(),
        message: e,
    };
    let render = |backend: FigureBackend<'_>| -> Result<(), PlotError> {
        let root = backend.into_drawing_area();
        root.fill(&WHITE).map_err(|e| draw_error(e.to_string()))?;
        draw(&root)?;
        root.present().map_err(|e| draw_error(e.to_string()))
    };
    let bytes = match format {
        Format::Png => {
            let mut buf = vec![255u8; (w * h * 3) as usize];
            render(FigureBackend::Bitmap(BitMapBackend::with_buffer(
                &mut buf,
                (w, h),
            )))?;
            encode_png(&buf, w, h).map_err(|e| PlotError::Write {
                path: path.to_path_buf(),
                source: std::io::Error::other(e),
            })?
        }
        Format::Svg => {
            let mut text = String::new();
            render(FigureBackend::Svg(SVGBackend::with_string(
                &mut text,
                (w, h),
            )))?;
            mark_svg(&text).into_bytes()
        }
        Format::Pdf => {
            let mut page = PdfPage::default();
            render(FigureBackend::Pdf(PdfBackend::new(&mut page, (w, h))))?;
            page.document(w, h)
        }
    };
    write_atomically(path, &bytes)
}

/// The SVG with [`SVG_MARK`] right after its opening `<svg ...>` tag.
pub(crate) fn mark_svg(svg: &str) -> String {
    match svg
        .find("<svg")
        .and_then(|i| svg[i..].find('>').map(|j| i + j + 1))
    {
        Some(end) => format!("{}\n{SVG_MARK}{}", &svg[..end], &svg[end..]),
        None => format!("{SVG_MARK}\n{svg}"),
    }
}

/// An RGB image as PNG bytes, with the text chunk `Software: platoon` that tells platoon's
/// figures from other images (so only those are replaced without `--force`).
pub fn encode_png(rgb: &[u8], w: u32, h: u32) -> Result<Vec<u8>, png::EncodingError> {
    let mut out = Vec::new();
    let mut enc = png::Encoder::new(&mut out, w, h);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.add_text_chunk("Software".to_string(), PNG_SOFTWARE.to_string())?;
    let mut writer = enc.write_header()?;
    writer.write_image_data(rgb)?;
    writer.finish()?;
    Ok(out)
}

/// Writes an RGB image as PNG through a temporary file beside `path`.
pub fn write_png(path: &Path, rgb: &[u8], w: u32, h: u32) -> Result<(), PlotError> {
    let png = encode_png(rgb, w, h).map_err(|e| PlotError::Write {
        path: path.to_path_buf(),
        source: std::io::Error::other(e),
    })?;
    write_atomically(path, &png)
}

/// Writes `bytes` as `path`: a temporary file of its own beside it, renamed over `path` when
/// complete.
pub(crate) fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), PlotError> {
    use std::sync::atomic::{AtomicU64, Ordering};
    static NEXT: AtomicU64 = AtomicU64::new(0);
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = path.with_file_name(format!(
        ".{name}.{}-{}.tmp",
        std::process::id(),
        NEXT.fetch_add(1, Ordering::Relaxed)
    ));
    let written = std::fs::File::options()
        .write(true)
        .create_new(true)
        .open(&tmp)
        .and_then(|mut f| {
            use std::io::Write;
            f.write_all(bytes)?;
            f.sync_all()
        })
        .and_then(|()| std::fs::rename(&tmp, path));
    written.map_err(|source| {
        let _ = std::fs::remove_file(&tmp);
        PlotError::Write {
            path: path.to_path_buf(),
            source,
        }
    })
}
