//! plotters-canvas's backend, drawing text without setting what is already set.
//!
//! plotters-canvas sets the context's font, alignment, baseline and colour before every text it
//! draws; Firefox parses the CSS font each time (about a twentieth of a redraw's main-thread
//! time with five charts, their tick labels and keys). [`Canvas`] sets each only when it
//! changes within one drawing. Everything else is plotters-canvas's.

use plotters_backend::text_anchor::{HPos, VPos};
use plotters_backend::{
    BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingBackend, DrawingErrorKind, FontTransform,
};
use plotters_canvas::CanvasBackend;
use wasm_bindgen::{JsCast, JsValue};
use web_sys::{CanvasRenderingContext2d, HtmlCanvasElement};

/// A drawing's error: plotters-canvas's (whose type the crate does not name) or the context's.
#[derive(Debug)]
pub struct CanvasError(String);

impl std::fmt::Display for CanvasError {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        write!(f, "canvas error: {}", self.0)
    }
}

impl std::error::Error for CanvasError {}

type Drawn = Result<(), DrawingErrorKind<CanvasError>>;

fn inner(r: Result<(), DrawingErrorKind<<CanvasBackend as DrawingBackend>::ErrorType>>) -> Drawn {
    r.map_err(|e| match e {
        DrawingErrorKind::DrawingError(e) => DrawingErrorKind::DrawingError(CanvasError(e.to_string())),
        DrawingErrorKind::FontError(e) => DrawingErrorKind::FontError(e),
    })
}

fn thrown(e: JsValue) -> DrawingErrorKind<CanvasError> {
    DrawingErrorKind::DrawingError(CanvasError(e.as_string().unwrap_or_else(|| format!("{e:?}"))))
}

/// The text state last set on the context in this drawing: font, alignment, baseline, colour.
#[derive(Default, PartialEq)]
struct TextState {
    font: String,
    align: &'static str,
    baseline: &'static str,
    color: String,
}

/// The canvas `id`'s drawing backend.
pub struct Canvas {
    inner: CanvasBackend,
    context: CanvasRenderingContext2d,
    /// None until the first text, and after a rotated one (whose `restore()` undoes it).
    text: Option<TextState>,
}

impl Canvas {
    pub fn new(id: &str) -> Option<Self> {
        let canvas: HtmlCanvasElement = web_sys::window()?.document()?.get_element_by_id(id)?.dyn_into().ok()?;
        let context = canvas.get_context("2d").ok()??.dyn_into().ok()?;
        Some(Canvas { inner: CanvasBackend::with_canvas_object(canvas)?, context, text: None })
    }
}

impl DrawingBackend for Canvas {
    type ErrorType = CanvasError;

    fn get_size(&self) -> (u32, u32) {
        self.inner.get_size()
    }

    fn ensure_prepared(&mut self) -> Drawn {
        inner(self.inner.ensure_prepared())
    }

    fn present(&mut self) -> Drawn {
        inner(self.inner.present())
    }

    fn draw_pixel(&mut self, point: BackendCoord, color: BackendColor) -> Drawn {
        inner(self.inner.draw_pixel(point, color))
    }

    fn draw_line<S: BackendStyle>(&mut self, from: BackendCoord, to: BackendCoord, style: &S) -> Drawn {
        inner(self.inner.draw_line(from, to, style))
    }

    fn draw_rect<S: BackendStyle>(
        &mut self,
        upper_left: BackendCoord,
        bottom_right: BackendCoord,
        style: &S,
        fill: bool,
    ) -> Drawn {
        inner(self.inner.draw_rect(upper_left, bottom_right, style, fill))
    }

    fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(&mut self, path: I, style: &S) -> Drawn {
        inner(self.inner.draw_path(path, style))
    }

    fn draw_circle<S: BackendStyle>(&mut self, center: BackendCoord, radius: u32, style: &S, fill: bool) -> Drawn {
        inner(self.inner.draw_circle(center, radius, style, fill))
    }

    fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(&mut self, vert: I, style: &S) -> Drawn {
        inner(self.inner.fill_polygon(vert, style))
    }

    fn draw_text<S: BackendTextStyle>(&mut self, text: &str, style: &S, pos: BackendCoord) -> Drawn {
        // plotters-canvas's own drawing of a text, but for the state already set.
        let color = style.color();
        if color.alpha == 0.0 {
            return Ok(());
        }
        let degrees: f64 = match style.transform() {
            FontTransform::None => 0.0,
            FontTransform::Rotate90 => 90.0,
            FontTransform::Rotate180 => 180.0,
            FontTransform::Rotate270 => 270.0,
        };
        let (mut x, mut y) = (f64::from(pos.0), f64::from(pos.1));
        if degrees != 0.0 {
            self.context.save();
            self.context.translate(x, y).map_err(thrown)?;
            self.context.rotate(degrees / 180.0 * std::f64::consts::PI).map_err(thrown)?;
            (x, y) = (0.0, 0.0);
        }
        let (r, g, b) = color.rgb;
        let want = TextState {
            font: format!("{} {}px {}", style.style().as_str(), style.size(), style.family().as_str()),
            align: match style.anchor().h_pos {
                HPos::Left => "start",
                HPos::Right => "end",
                HPos::Center => "center",
            },
            baseline: match style.anchor().v_pos {
                VPos::Top => "top",
                VPos::Center => "middle",
                VPos::Bottom => "bottom",
            },
            color: format!("rgba({r},{g},{b},{})", color.alpha),
        };
        let had = self.text.take().unwrap_or_default();
        if had.baseline != want.baseline {
            self.context.set_text_baseline(want.baseline);
        }
        if had.align != want.align {
            self.context.set_text_align(want.align);
        }
        // The other drawings set the fill colour too: always set.
        self.context.set_fill_style_str(&want.color);
        if had.font != want.font {
            self.context.set_font(&want.font);
        }
        let drawn = self.context.fill_text(text, x, y).map_err(thrown);
        if degrees != 0.0 {
            // restore() returns the state to before save(): as it was (`had`), not `want`.
            self.context.restore();
            self.text = Some(had);
        } else {
            self.text = Some(want);
        }
        drawn
    }

    fn blit_bitmap(&mut self, pos: BackendCoord, size: (u32, u32), src: &[u8]) -> Drawn {
        inner(self.inner.blit_bitmap(pos, size, src))
    }
}
