//! A small vector PDF backend for plotters: lines, rectangles, paths, polygons and circles as
//! PDF path operators, text as the glyph outlines of the bundled font (DejaVu Sans, through
//! `ab_glyph`) filled as PDF curves, so no font is embedded and every glyph the font has
//! renders (θ, ω, Δ, γ̂). Transparency through one `ExtGState` per alpha. One page, in the
//! figure's pixels as points, its content stream compressed with Flate.

use std::fmt::Write as _;
use std::io::Write as _;
use std::sync::OnceLock;

use ab_glyph::{Font, FontRef, OutlineCurve, ScaleFont};
use plotters_backend::text_anchor::{HPos, VPos};
use plotters_backend::{
    BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingBackend, DrawingErrorKind,
    FontStyle, FontTransform,
};

use super::PNG_SOFTWARE;

/// What the backend drew: the content stream, and the alphas it needs states for.
#[derive(Debug, Default)]
pub struct PdfPage {
    ops: String,
    /// Alphas in percent, the `ExtGState` `/GSk` of each.
    alphas: Vec<u8>,
    /// The current stroke and fill colours and alpha, to leave out repeated operators.
    stroke: Option<(u8, u8, u8)>,
    fill: Option<(u8, u8, u8)>,
    alpha: Option<u8>,
    width: Option<u32>,
}

/// The PDF backend (module docs).
pub struct PdfBackend<'a> {
    page: &'a mut PdfPage,
    size: (u32, u32),
}

/// The error of a [`PdfBackend`] (it has none: its drawing cannot fail).
#[derive(Debug)]
pub struct PdfError;

impl std::fmt::Display for PdfError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("PDF drawing failed")
    }
}

impl std::error::Error for PdfError {}

type R = Result<(), DrawingErrorKind<PdfError>>;

/// A number in the content stream: at most two decimals, no trailing zeros.
fn num(x: f64) -> String {
    let s = format!("{:.2}", x);
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" || s.is_empty() {
        "0".into()
    } else {
        s.into()
    }
}

impl<'a> PdfBackend<'a> {
    /// Draws into `page`; the y axis points down, like the other backends (a `cm` flips the
    /// page).
    pub fn new(page: &'a mut PdfPage, size: (u32, u32)) -> PdfBackend<'a> {
        let _ = writeln!(page.ops, "1 0 0 -1 0 {} cm 1 J 1 j", size.1);
        PdfBackend { page, size }
    }

    fn set_alpha(&mut self, alpha: f64) {
        let a = (alpha.clamp(0.0, 1.0) * 100.0).round() as u8;
        if self.page.alpha == Some(a) {
            return;
        }
        self.page.alpha = Some(a);
        let k = match self.page.alphas.iter().position(|x| *x == a) {
            Some(k) => k,
            None => {
                self.page.alphas.push(a);
                self.page.alphas.len() - 1
            }
        };
        let _ = writeln!(self.page.ops, "/GS{k} gs");
    }

    fn set_stroke(&mut self, c: BackendColor, width: u32) {
        self.set_alpha(c.alpha);
        if self.page.stroke != Some(c.rgb) {
            self.page.stroke = Some(c.rgb);
            let (r, g, b) = c.rgb;
            let _ = writeln!(
                self.page.ops,
                "{} {} {} RG",
                num(f64::from(r) / 255.0),
                num(f64::from(g) / 255.0),
                num(f64::from(b) / 255.0)
            );
        }
        if self.page.width != Some(width) {
            self.page.width = Some(width);
            let _ = writeln!(self.page.ops, "{width} w");
        }
    }

    fn set_fill(&mut self, c: BackendColor) {
        self.set_alpha(c.alpha);
        if self.page.fill != Some(c.rgb) {
            self.page.fill = Some(c.rgb);
            let (r, g, b) = c.rgb;
            let _ = writeln!(
                self.page.ops,
                "{} {} {} rg",
                num(f64::from(r) / 255.0),
                num(f64::from(g) / 255.0),
                num(f64::from(b) / 255.0)
            );
        }
    }

    fn path(&mut self, points: impl IntoIterator<Item = (f64, f64)>, close: bool) -> bool {
        let mut any = false;
        for (i, (x, y)) in points.into_iter().enumerate() {
            let op = if i == 0 { "m" } else { "l" };
            let _ = write!(self.page.ops, "{} {} {op} ", num(x), num(y));
            any = true;
        }
        if any && close {
            self.page.ops.push_str("h ");
        }
        any
    }
}

fn font(bold: bool) -> &'static FontRef<'static> {
    static REGULAR: OnceLock<FontRef<'static>> = OnceLock::new();
    static BOLD: OnceLock<FontRef<'static>> = OnceLock::new();
    let (cell, bytes) = if bold {
        (&BOLD, dejavu::sans::bold())
    } else {
        (&REGULAR, dejavu::sans::regular())
    };
    cell.get_or_init(|| FontRef::try_from_slice(bytes).expect("the bundled font is valid"))
}

impl DrawingBackend for PdfBackend<'_> {
    type ErrorType = PdfError;

    fn get_size(&self) -> (u32, u32) {
        self.size
    }

    fn ensure_prepared(&mut self) -> R {
        Ok(())
    }

    fn present(&mut self) -> R {
        Ok(())
    }

    fn draw_pixel(&mut self, (x, y): BackendCoord, color: BackendColor) -> R {
        if color.alpha == 0.0 {
            return Ok(());
        }
        self.set_fill(color);
        let _ = writeln!(self.page.ops, "{x} {y} 1 1 re f");
        Ok(())
    }

    fn draw_line<S: BackendStyle>(&mut self, from: BackendCoord, to: BackendCoord, style: &S) -> R {
        self.draw_path([from, to], style)
    }

    fn draw_rect<S: BackendStyle>(
        &mut self,
        (x0, y0): BackendCoord,
        (x1, y1): BackendCoord,
        style: &S,
        fill: bool,
    ) -> R {
        let c = style.color();
        if c.alpha == 0.0 {
            return Ok(());
        }
        let (x0, x1) = (x0.min(x1), x0.max(x1));
        let (y0, y1) = (y0.min(y1), y0.max(y1));
        if fill {
            self.set_fill(c);
            let _ = writeln!(
                self.page.ops,
                "{x0} {y0} {} {} re f",
                x1 - x0 + 1,
                y1 - y0 + 1
            );
        } else {
            self.set_stroke(c, style.stroke_width().max(1));
            let _ = writeln!(self.page.ops, "{x0} {y0} {} {} re S", x1 - x0, y1 - y0);
        }
        Ok(())
    }

    fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        style: &S,
    ) -> R {
        let c = style.color();
        if c.alpha == 0.0 || style.stroke_width() == 0 {
            return Ok(());
        }
        self.set_stroke(c, style.stroke_width());
        let points: Vec<(f64, f64)> = path
            .into_iter()
            .map(|(x, y)| (f64::from(x), f64::from(y)))
            .collect();
        if points.len() == 1 {
            // a dot: a zero-length line with round caps
            let (x, y) = points[0];
            let _ = writeln!(
                self.page.ops,
                "{} {} m {} {} l S",
                num(x),
                num(y),
                num(x),
                num(y)
            );
        } else if self.path(points, false) {
            self.page.ops.push_str("S\n");
        }
        Ok(())
    }

    fn draw_circle<S: BackendStyle>(
        &mut self,
        (cx, cy): BackendCoord,
        radius: u32,
        style: &S,
        fill: bool,
    ) -> R {
        let c = style.color();
        if c.alpha == 0.0 {
            return Ok(());
        }
        let (cx, cy, r) = (f64::from(cx), f64::from(cy), f64::from(radius));
        // four cubic arcs
        let k = 0.552_284_75 * r;
        let ops = &mut String::new();
        let _ = write!(ops, "{} {} m ", num(cx + r), num(cy));
        for (p1, p2, p3) in [
            ((cx + r, cy + k), (cx + k, cy + r), (cx, cy + r)),
            ((cx - k, cy + r), (cx - r, cy + k), (cx - r, cy)),
            ((cx - r, cy - k), (cx - k, cy - r), (cx, cy - r)),
            ((cx + k, cy - r), (cx + r, cy - k), (cx + r, cy)),
        ] {
            let _ = write!(
                ops,
                "{} {} {} {} {} {} c ",
                num(p1.0),
                num(p1.1),
                num(p2.0),
                num(p2.1),
                num(p3.0),
                num(p3.1)
            );
        }
        if fill {
            self.set_fill(c);
            ops.push_str("f\n");
        } else {
            self.set_stroke(c, style.stroke_width().max(1));
            ops.push_str("S\n");
        }
        self.page.ops.push_str(ops);
        Ok(())
    }

    fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        vert: I,
        style: &S,
    ) -> R {
        let c = style.color();
        if c.alpha == 0.0 {
            return Ok(());
        }
        self.set_fill(c);
        let points = vert.into_iter().map(|(x, y)| (f64::from(x), f64::from(y)));
        if self.path(points, true) {
            self.page.ops.push_str("f\n");
        }
        Ok(())
    }

    fn draw_text<TStyle: BackendTextStyle>(
        &mut self,
        text: &str,
        style: &TStyle,
        pos: BackendCoord,
    ) -> R {
        let color = style.color();
        if color.alpha == 0.0 || text.is_empty() {
            return Ok(());
        }
        let ((min_x, min_y), (max_x, max_y)) = style
            .layout_box(text)
            .map_err(|e| DrawingErrorKind::FontError(Box::new(e)))?;
        let (width, height) = (f64::from(max_x - min_x), f64::from(max_y - min_y));
        // placed like plotters' own text: the layout box at the anchor, the baseline half the
        // font size below its top
        let dx = match style.anchor().h_pos {
            HPos::Left => 0.0,
            HPos::Right => -width,
            HPos::Center => -width / 2.0,
        };
        let dy = match style.anchor().v_pos {
            VPos::Top => 0.0,
            VPos::Center => -height / 2.0,
            VPos::Bottom => -height,
        };
        let size = style.size() as f32;
        let f = font(matches!(style.style(), FontStyle::Bold));
        let scaled = f.as_scaled(size);
        let (sx, sy) = (
            f64::from(scaled.h_scale_factor()),
            f64::from(scaled.v_scale_factor()),
        );
        let transform = style.transform();
        let (px, py) = (f64::from(pos.0), f64::from(pos.1));
        let place = |lx: f64, ly: f64| -> (f64, f64) {
            let (x, y) = (lx + dx, ly + dy);
            let (x, y) = match transform {
                FontTransform::None => (x, y),
                FontTransform::Rotate90 => (-y, x),
                FontTransform::Rotate180 => (-x, -y),
                FontTransform::Rotate270 => (y, -x),
            };
            (px + x, py + y)
        };
        let baseline = f64::from(size) / 2.0;
        let mut ops = String::new();
        let mut pen = 0.0f64;
        let mut prev = None;
        for ch in text.chars() {
            let id = f.glyph_id(ch);
            if let Some(p) = prev {
                pen += f64::from(scaled.kern(p, id));
            }
            prev = Some(id);
            if let Some(outline) = f.outline(id) {
                let at = |p: ab_glyph::Point| {
                    place(pen + f64::from(p.x) * sx, baseline - f64::from(p.y) * sy)
                };
                let mut last: Option<ab_glyph::Point> = None;
                for curve in &outline.curves {
                    let (start, end) = match curve {
                        OutlineCurve::Line(a, b) => (*a, *b),
                        OutlineCurve::Quad(a, _, c) => (*a, *c),
                        OutlineCurve::Cubic(a, _, _, d) => (*a, *d),
                    };
                    if last != Some(start) {
                        let (x, y) = at(start);
                        let _ = write!(ops, "{} {} m ", num(x), num(y));
                    }
                    match curve {
                        OutlineCurve::Line(_, b) => {
                            let (x, y) = at(*b);
                            let _ = write!(ops, "{} {} l ", num(x), num(y));
                        }
                        OutlineCurve::Quad(a, b, c) => {
                            // the quadratic as a cubic
                            let (a, b, c) = (at(*a), at(*b), at(*c));
                            let c1 = (a.0 + 2.0 / 3.0 * (b.0 - a.0), a.1 + 2.0 / 3.0 * (b.1 - a.1));
                            let c2 = (c.0 + 2.0 / 3.0 * (b.0 - c.0), c.1 + 2.0 / 3.0 * (b.1 - c.1));
                            let _ = write!(
                                ops,
                                "{} {} {} {} {} {} c ",
                                num(c1.0),
                                num(c1.1),
                                num(c2.0),
                                num(c2.1),
                                num(c.0),
                                num(c.1)
                            );
                        }
                        OutlineCurve::Cubic(_, b, c, d) => {
                            let (b, c, d) = (at(*b), at(*c), at(*d));
                            let _ = write!(
                                ops,
                                "{} {} {} {} {} {} c ",
                                num(b.0),
                                num(b.1),
                                num(c.0),
                                num(c.1),
                                num(d.0),
                                num(d.1)
                            );
                        }
                    }
                    last = Some(end);
                }
            }
            pen += f64::from(scaled.h_advance(id));
        }
        if !ops.is_empty() {
            self.set_fill(color);
            self.page.ops.push_str(&ops);
            self.page.ops.push_str("f\n");
        }
        Ok(())
    }
}

impl PdfPage {
    /// The PDF document of the page (`w` x `h` points): the info dictionary with
    /// `/Producer (platoon)`, catalog, pages, the page, its compressed content stream and the
    /// transparency states, then the cross-reference table.
    pub fn document(&self, w: u32, h: u32) -> Vec<u8> {
        let mut content =
            flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
        let content = content
            .write_all(self.ops.as_bytes())
            .and_then(|()| content.finish())
            .expect("compressing into memory does not fail");
        // the info dictionary first, so that the mark is within the file's first bytes
        let mut gs = String::new();
        for k in 0..self.alphas.len() {
            let _ = write!(gs, "/GS{k} {} 0 R ", 6 + k);
        }
        let mut objects: Vec<Vec<u8>> = vec![
            format!("<< /Producer ({PNG_SOFTWARE}) /Creator ({PNG_SOFTWARE}) >>").into_bytes(),
            b"<< /Type /Catalog /Pages 3 0 R >>".to_vec(),
            b"<< /Type /Pages /Kids [4 0 R] /Count 1 >>".to_vec(),
            format!(
                "<< /Type /Page /Parent 3 0 R /MediaBox [0 0 {w} {h}] /Resources << /ExtGState << {gs}>> >> /Contents 5 0 R >>"
            )
            .into_bytes(),
        ];
        let mut stream = format!(
            "<< /Length {} /Filter /FlateDecode >>\nstream\n",
            content.len()
        )
        .into_bytes();
        stream.extend(&content);
        stream.extend(b"\nendstream");
        objects.push(stream);
        for a in &self.alphas {
            let a = num(f64::from(*a) / 100.0);
            objects.push(format!("<< /Type /ExtGState /CA {a} /ca {a} >>").into_bytes());
        }
        let mut out = b"%PDF-1.4\n%\xe2\xe3\xcf\xd3\n".to_vec();
        let mut offsets = Vec::with_capacity(objects.len());
        for (i, body) in objects.iter().enumerate() {
            offsets.push(out.len());
            out.extend(format!("{} 0 obj\n", i + 1).as_bytes());
            out.extend(body);
            out.extend(b"\nendobj\n");
        }
        let xref = out.len();
        out.extend(format!("xref\n0 {}\n0000000000 65535 f \n", objects.len() + 1).as_bytes());
        for o in offsets {
            out.extend(format!("{o:010} 00000 n \n").as_bytes());
        }
        out.extend(
            format!(
                "trailer\n<< /Size {} /Root 2 0 R /Info 1 0 R >>\nstartxref\n{xref}\n%%EOF\n",
                objects.len() + 1
            )
            .as_bytes(),
        );
        out
    }
}
