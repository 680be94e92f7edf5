//! The charts' own work, without a canvas: `cargo bench -p ridelab-bench --bench charts`.
//! Case 1's four time charts of the three modes (the page's K_f step redraws them all) drawn
//! at 800x300 onto a backend that draws nothing, so that what is timed is plotters' layout and
//! the charts' decimation, simplification and extents, the part of a redraw the browser does
//! not do (docs/performance.md, "Where Firefox's time goes").

use criterion::{criterion_group, criterion_main, Criterion};
use plotters::drawing::IntoDrawingArea;
use plotters_backend::{BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingBackend, DrawingErrorKind};
use ridelab_browser::charts::{self, ChartKind};
use ridelab_browser::session::Session;
use ridelab_model::{presets, Mode};
use std::hint::black_box;

/// A backend of `w` x `h` pixels that draws nothing (its text 7 px a character, 12 high).
struct Nothing(u32, u32);

#[derive(Debug)]
struct Never;

impl std::fmt::Display for Never {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("never")
    }
}

impl std::error::Error for Never {}

/// What every drawing call answers.
type Done = Result<(), DrawingErrorKind<Never>>;

/// Every point of a path or polygon taken (so that plotters makes them), none drawn.
fn taken(points: impl IntoIterator<Item = BackendCoord>) -> Done {
    points.into_iter().for_each(|p| {
        black_box(p);
    });
    Ok(())
}

impl DrawingBackend for Nothing {
    type ErrorType = Never;
    fn get_size(&self) -> (u32, u32) {
        (self.0, self.1)
    }
    fn ensure_prepared(&mut self) -> Done {
        Ok(())
    }
    fn present(&mut self) -> Done {
        Ok(())
    }
    fn draw_pixel(&mut self, p: BackendCoord, _: BackendColor) -> Done {
        black_box(p);
        Ok(())
    }
    fn draw_line<S: BackendStyle>(&mut self, a: BackendCoord, b: BackendCoord, _: &S) -> Done {
        black_box((a, b));
        Ok(())
    }
    fn draw_rect<S: BackendStyle>(&mut self, a: BackendCoord, b: BackendCoord, _: &S, _: bool) -> Done {
        black_box((a, b));
        Ok(())
    }
    fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(&mut self, path: I, _: &S) -> Done {
        taken(path)
    }
    fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(&mut self, vert: I, _: &S) -> Done {
        taken(vert)
    }
    fn draw_circle<S: BackendStyle>(&mut self, c: BackendCoord, r: u32, _: &S, _: bool) -> Done {
        black_box((c, r));
        Ok(())
    }
    fn draw_text<S: BackendTextStyle>(&mut self, text: &str, _: &S, p: BackendCoord) -> Done {
        black_box((text, p));
        Ok(())
    }
    fn estimate_text_size<S: BackendTextStyle>(
        &self,
        text: &str,
        _: &S,
    ) -> Result<(u32, u32), DrawingErrorKind<Never>> {
        Ok((7 * text.chars().count() as u32, 12))
    }
}

fn bench(c: &mut Criterion) {
    let mut session = Session::new();
    session.set_scenario(presets::case1());
    let modes = [Mode::None, Mode::Arc, Mode::Prc];
    session.run(&modes);
    let kinds = [ChartKind::Cabin, ChartKind::Pressure, ChartKind::Boom, ChartKind::Valve];
    c.bench_function("case1_time_charts_x4", |b| {
        b.iter(|| {
            for kind in kinds {
                let spec = session.chart(kind, &modes, f64::NAN, 1.0);
                let area = Nothing(800, 300).into_drawing_area();
                black_box(charts::draw(&area, &spec).unwrap());
            }
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
