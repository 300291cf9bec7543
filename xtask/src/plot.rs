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

/// One panel of a side view: the time and the particles' (horizontal, vertical, speed).
pub struct SideFrame {
    /// Time of the frame, s.
    pub t: f64,
    /// Particles projected onto the view plane: (horizontal m, vertical m, speed m/s).
    pub points: Vec<(f64, f64, f64)>,
}

/// A speed colour ramp (dark blue, cyan, yellow, red) for `s` in [0, 1].
fn ramp(s: f64) -> RGBColor {
    const STOPS: [(f64, [f64; 3]); 4] = [
        (0.0, [20.0, 30.0, 140.0]),
        (0.35, [30.0, 180.0, 200.0]),
        (0.7, [240.0, 220.0, 40.0]),
        (1.0, [200.0, 30.0, 30.0]),
    ];
    let s = s.clamp(0.0, 1.0);
    let i = STOPS.iter().rposition(|st| st.0 <= s).unwrap_or(0).min(2);
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    let f = (s - a.0) / (b.0 - a.0);
    let c = |k: usize| (a.1[k] + f * (b.1[k] - a.1[k])).round() as u8;
    RGBColor(c(0), c(1), c(2))
}

/// Side views of a free-surface flow at several times, one panel per frame: the particles
/// projected onto the view plane and binned into pixels of `pixel` metres (so a 100,000
/// particle frame stays a small file), each pixel coloured by the mean speed of its particles
/// on one scale for all panels (`v_max`, m/s).
pub fn side_views(
    path: &Path,
    title: &str,
    frames: &[SideFrame],
    (h0, h1): (f64, f64),
    (v0, v1): (f64, f64),
    pixel: f64,
    v_max: f64,
) -> anyhow::Result<()> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir)?;
    }
    let cols = if frames.len() > 3 {
        2
    } else {
        frames.len().max(1)
    };
    let rows = frames.len().div_ceil(cols).max(1);
    let aspect = (v1 - v0) / (h1 - h0);
    let pw = 520u32;
    let ph = ((pw as f64 - 60.0) * aspect + 70.0).round() as u32;
    let root = SVGBackend::new(path, (pw * cols as u32, ph * rows as u32 + 60)).into_drawing_area();
    root.fill(&WHITE)?;
    let (head, body) = root.split_vertically(60);
    head.titled(
        &format!("{title} (colour: speed, 0 to {v_max:.2} m/s)"),
        ("sans-serif", 18),
    )?;
    let (nh, nv) = (
        ((h1 - h0) / pixel).ceil() as usize,
        ((v1 - v0) / pixel).ceil() as usize,
    );
    for (panel, frame) in body.split_evenly((rows, cols)).iter().zip(frames) {
        let mut sum = vec![(0.0f64, 0u32); nh * nv];
        for &(x, z, v) in &frame.points {
            let (i, k) = (((x - h0) / pixel).floor(), ((z - v0) / pixel).floor());
            if i >= 0.0 && k >= 0.0 && (i as usize) < nh && (k as usize) < nv {
                let cell = &mut sum[k as usize * nh + i as usize];
                cell.0 += v;
                cell.1 += 1;
            }
        }
        let mut chart = ChartBuilder::on(panel)
            .caption(format!("t = {:.3} s", frame.t), ("sans-serif", 15))
            .margin(6)
            .x_label_area_size(26)
            .y_label_area_size(40)
            .build_cartesian_2d(h0..h1, v0..v1)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_labels(5)
            .y_labels(4)
            .draw()?;
        chart.draw_series(sum.iter().enumerate().filter(|c| c.1 .1 > 0).map(|(c, s)| {
            let (i, k) = ((c % nh) as f64, (c / nh) as f64);
            let col = ramp(s.0 / s.1 as f64 / v_max.max(1e-30));
            Rectangle::new(
                [
                    (h0 + i * pixel, v0 + k * pixel),
                    (h0 + (i + 1.0) * pixel, v0 + (k + 1.0) * pixel),
                ],
                col.filled(),
            )
        }))?;
    }
    root.present()?;
    Ok(())
}
