//! SVG plots for the reports (plotters' SVG backend: no system fonts or libraries needed).

use plotters::prelude::*;
use std::path::Path;

/// One series of a plot.
pub struct Series {
    /// Legend text.
    pub label: String,
    /// Points (x, y).
    pub points: Vec<(f64, f64)>,
    /// Drawn as markers (true) or as a line.
    pub markers: bool,
    /// Colour index into the palette.
    pub colour: usize,
}

fn colour(i: usize) -> RGBColor {
    const P: [RGBColor; 8] = [
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
        RGBColor(214, 39, 40),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(127, 127, 127),
    ];
    P[i % P.len()]
}

/// A line/marker plot, linear or log-log axes.
pub fn xy(
    path: &Path,
    title: &str,
    (xl, yl): (&str, &str),
    series: &[Series],
    log: bool,
) -> anyhow::Result<()> {
    let pts = series.iter().flat_map(|s| s.points.iter().copied());
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for (x, y) in pts {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir)?;
    }
    let root = SVGBackend::new(path, (800, 560)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut builder = ChartBuilder::on(&root);
    let chart = builder
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(44)
        .y_label_area_size(70);
    macro_rules! draw {
        ($c:expr) => {{
            let mut c = $c;
            c.configure_mesh().x_desc(xl).y_desc(yl).draw()?;
            for s in series {
                let col = colour(s.colour);
                if s.markers {
                    c.draw_series(s.points.iter().map(|&p| Circle::new(p, 3, col.filled())))?
                        .label(s.label.clone())
                        .legend(move |(x, y)| Circle::new((x + 10, y), 3, col.filled()));
                } else {
                    c.draw_series(LineSeries::new(
                        s.points.iter().copied(),
                        col.stroke_width(2),
                    ))?
                    .label(s.label.clone())
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], col.stroke_width(2))
                    });
                }
            }
            c.configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .position(SeriesLabelPosition::UpperRight)
                .draw()?;
        }};
    }
    if log {
        let (x0, x1) = (x0 / 1.3, x1 * 1.3);
        let (y0, y1) = (y0 / 1.5, y1 * 1.5);
        draw!(chart.build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())?);
    } else {
        let pad = 0.05 * (y1 - y0).max(1e-30);
        draw!(chart.build_cartesian_2d(x0..x1, (y0 - pad)..(y1 + pad))?);
    }
    root.present()?;
    Ok(())
}
