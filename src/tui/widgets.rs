//! The TUI's widgets: concept heatmaps (Fig. 5.1), the game frame, β over an episode (Fig. 5.3),
//! clause weights (Fig. 5.4), progress curves and the status line. Each one renders plain data
//! into a ratatui [`Buffer`], so tests can check cells without a terminal.

use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::{Color, Modifier, Style};
use ratatui::symbols::Marker;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Axis, Block, Chart, Dataset, GraphType, Paragraph, Widget};

use crate::heatmap::Heatmap;
use crate::objects::GameObject;

/// The upper half block: fg colours the upper pixel, bg the lower one.
pub const HALF_BLOCK: &str = "▀";

pub use crate::heatmap::{ascii_level, ASCII_RAMP};

/// Colour stops of the heatmap ramp (viridis), at 0, 0.25, 0.5, 0.75 and 1.
const STOPS: [(u8, u8, u8); 5] = [(68, 1, 84), (59, 82, 139), (33, 145, 140), (94, 201, 98), (253, 231, 37)];

/// Colour of a truth value: viridis, clamped to [0, 1] (NaN counts as 0).
pub fn palette(value: f32) -> Color {
    let v = if value.is_nan() { 0.0 } else { value.clamp(0.0, 1.0) };
    let pos = v * (STOPS.len() - 1) as f32;
    let i = (pos.floor() as usize).min(STOPS.len() - 2);
    let t = pos - i as f32;
    let mix = |a: u8, b: u8| (f32::from(a) + (f32::from(b) - f32::from(a)) * t).round() as u8;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    Color::Rgb(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}


/// Colour of the outline of an object of `category` drawn over a heatmap or a frame.
pub fn object_color(category: &str) -> Color {
    match category {
        "Player" => Color::Rgb(255, 80, 80),
        "Ladder" => Color::Rgb(255, 255, 255),
        "Platform" => Color::Rgb(200, 200, 200),
        "Diver" => Color::Rgb(255, 160, 0),
        "Child" => Color::Rgb(255, 120, 255),
        _ => Color::Rgb(0, 220, 255),
    }
}

/// Objects worth drawing over a heatmap: the scene's fixtures and reference objects (platforms,
/// ladders, Seaquest's divers), not the HUD.
pub fn is_overlay(category: &str) -> bool {
    matches!(category, "Ladder" | "Platform" | "Diver" | "Child")
}

/// The pixel grid (width, height) of the largest picture of a `scene_w × scene_h` scene that fits
/// into `area` with half-block cells (one column and two pixel rows per cell).
pub fn fit_pixels(area: Rect, scene_w: f64, scene_h: f64) -> (usize, usize) {
    let (aw, ah) = (area.width as f64, 2.0 * area.height as f64);
    if aw <= 0.0 || ah <= 0.0 || scene_w <= 0.0 || scene_h <= 0.0 {
        return (0, 0);
    }
    let aspect = scene_w / scene_h;
    if aw / ah > aspect {
        (((ah * aspect).round() as usize).max(1).min(area.width as usize), ah as usize)
    } else {
        (aw as usize, ((aw / aspect).round() as usize).max(1).min(2 * area.height as usize))
    }
}

/// A picture of `w × h` pixels (row-major colours) with per-pixel marks.
struct Picture {
    w: usize,
    h: usize,
    pixels: Vec<Color>,
    /// Grey levels in [0, 1] for the ASCII fallback.
    levels: Vec<f32>,
}

impl Picture {
    /// Draws the outlines of `objects` (scene coordinates of a `scene_w × scene_h` scene).
    fn outline(&mut self, objects: &[&GameObject], scene_w: f64, scene_h: f64) {
        for o in objects {
            let sx = |x: f64| ((x * self.w as f64 / scene_w).floor().max(0.0) as usize).min(self.w.saturating_sub(1));
            let sy = |y: f64| ((y * self.h as f64 / scene_h).floor().max(0.0) as usize).min(self.h.saturating_sub(1));
            if o.x as f64 >= scene_w || o.y as f64 >= scene_h || o.x + o.w <= 0 || o.y + o.h <= 0 {
                continue;
            }
            let (x0, x1) = (sx(o.x as f64), sx((o.x + o.w.max(1) - 1) as f64));
            let (y0, y1) = (sy(o.y as f64), sy((o.y + o.h.max(1) - 1) as f64));
            let c = object_color(o.category);
            for x in x0..=x1 {
                self.pixels[y0 * self.w + x] = c;
                self.pixels[y1 * self.w + x] = c;
            }
            for y in y0..=y1 {
                self.pixels[y * self.w + x0] = c;
                self.pixels[y * self.w + x1] = c;
            }
        }
    }

    /// Renders with half blocks (colour) or the ASCII ramp at the top-left of `area`.
    fn render(&self, area: Rect, buf: &mut Buffer, color: bool) {
        let lines = self.h.div_ceil(2);
        for ly in 0..lines.min(area.height as usize) {
            for x in 0..self.w.min(area.width as usize) {
                let top = ly * 2;
                let bottom = (top + 1).min(self.h - 1);
                let cell = &mut buf[(area.x + x as u16, area.y + ly as u16)];
                if color {
                    cell.set_symbol(HALF_BLOCK).set_fg(self.pixels[top * self.w + x]).set_bg(self.pixels[bottom * self.w + x]);
                } else {
                    let v = 0.5 * (self.levels[top * self.w + x] + self.levels[bottom * self.w + x]);
                    cell.set_char(ascii_level(v));
                }
            }
        }
    }
}

/// One concept heatmap (Fig. 5.1): the predicate's truth value over the scene, in half-block
/// cells, with the scene's platforms and ladders (or divers) outlined, the reference objects
/// marked `O` and a legend on the last line.
pub struct HeatmapView<'a> {
    /// The heatmap.
    pub map: &'a Heatmap,
    /// Objects of the scene drawn over it (filtered by [`is_overlay`]).
    pub objects: &'a [GameObject],
    /// Colours (half blocks) or the ASCII ramp.
    pub color: bool,
}

impl HeatmapView<'_> {
    /// The legend line: the ramp from 0 to 1 and what the marks mean (shorter when `width` is
    /// narrow).
    pub fn legend(color: bool, width: u16) -> Line<'static> {
        let mut spans = vec![Span::raw("0 ")];
        if color {
            for i in 0..10 {
                spans.push(Span::styled(" ", Style::default().bg(palette(i as f32 / 9.0))));
            }
        } else {
            spans.push(Span::raw(String::from_utf8_lossy(ASCII_RAMP).into_owned()));
        }
        if width >= 48 {
            spans.push(Span::raw(" 1  O reference"));
            if color {
                spans.push(Span::raw("  □ platforms/ladders"));
            }
        } else {
            spans.push(Span::raw(" 1  O ref"));
        }
        Line::from(spans)
    }

    /// The cell of `area` holding scene point (x, y) when the map is drawn there.
    pub fn cell_of(&self, area: Rect, x: f64, y: f64) -> Option<(u16, u16)> {
        let body = Rect { height: area.height.saturating_sub(1), ..area };
        let (w, h) = fit_pixels(body, self.map.width, self.map.height);
        if w == 0 || h == 0 {
            return None;
        }
        let px = ((x / self.map.width * w as f64) as usize).min(w - 1);
        let py = ((y / self.map.height * h as f64) as usize).min(h - 1);
        Some((area.x + px as u16, area.y + (py / 2) as u16))
    }
}

impl Widget for &HeatmapView<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        if area.height < 2 || area.width < 4 || self.map.cols == 0 || self.map.rows == 0 || self.map.values.is_empty() {
            return;
        }
        let body = Rect { height: area.height - 1, ..area };
        let (w, h) = fit_pixels(body, self.map.width, self.map.height);
        if w == 0 || h == 0 {
            return;
        }
        let mut levels = Vec::with_capacity(w * h);
        for py in 0..h {
            for px in 0..w {
                let x = (px as f64 + 0.5) * self.map.width / w as f64;
                let y = (py as f64 + 0.5) * self.map.height / h as f64;
                levels.push(self.map.at_point(x, y));
            }
        }
        let pixels = levels.iter().map(|v| palette(*v)).collect();
        let mut picture = Picture { w, h, pixels, levels };
        let overlay: Vec<&GameObject> = self.objects.iter().filter(|o| is_overlay(o.category)).collect();
        picture.outline(&overlay, self.map.width, self.map.height);
        picture.render(body, buf, self.color);
        for [x, y] in &self.map.references {
            if let Some((cx, cy)) = self.cell_of(area, f64::from(*x), f64::from(*y)) {
                let cell = &mut buf[(cx, cy)];
                cell.set_char('O');
                if self.color {
                    cell.set_fg(Color::White).set_bg(Color::Black);
                }
            }
        }
        let legend = Rect { y: area.y + area.height - 1, height: 1, ..area };
        Paragraph::new(HeatmapView::legend(self.color, area.width)).render(legend, buf);
    }
}

/// The current screen of one env (210×160 RGB) in half blocks, with the objects outlined.
pub struct FrameView<'a> {
    /// The frame.
    pub frame: &'a crate::train::Frame,
    /// Colours or an ASCII luminance ramp.
    pub color: bool,
}

impl Widget for &FrameView<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let f = self.frame;
        if f.width == 0 || f.height == 0 || f.rgb.len() < f.width * f.height * 3 {
            return;
        }
        let (w, h) = fit_pixels(area, f.width as f64, f.height as f64);
        if w == 0 || h == 0 {
            return;
        }
        let mut pixels = Vec::with_capacity(w * h);
        let mut levels = Vec::with_capacity(w * h);
        for py in 0..h {
            let (y0, y1) = (py * f.height / h, ((py + 1) * f.height / h).max(py * f.height / h + 1));
            for px in 0..w {
                let (x0, x1) = (px * f.width / w, ((px + 1) * f.width / w).max(px * f.width / w + 1));
                let (mut r, mut g, mut b, mut n) = (0u32, 0u32, 0u32, 0u32);
                for y in y0..y1.min(f.height) {
                    for x in x0..x1.min(f.width) {
                        let i = (y * f.width + x) * 3;
                        r += u32::from(f.rgb[i]);
                        g += u32::from(f.rgb[i + 1]);
                        b += u32::from(f.rgb[i + 2]);
                        n += 1;
                    }
                }
                let n = n.max(1);
                let (r, g, b) = ((r / n) as u8, (g / n) as u8, (b / n) as u8);
                pixels.push(Color::Rgb(r, g, b));
                levels.push((0.299 * f32::from(r) + 0.587 * f32::from(g) + 0.114 * f32::from(b)) / 255.0);
            }
        }
        let mut picture = Picture { w, h, pixels, levels };
        if self.color {
            let objects: Vec<&GameObject> = f.objects.iter().collect();
            picture.outline(&objects, f.width as f64, f.height as f64);
        }
        picture.render(area, buf, self.color);
    }
}

/// The name of ALE action `action`, or `–`.
pub fn action_name(action: Option<usize>) -> &'static str {
    action.and_then(|a| crate::logic::ALE_ACTIONS.get(a).copied()).unwrap_or("–")
}

/// β over the current episode of env 0 (Fig. 5.3), as a line chart on [0, 1].
pub struct BetaChart<'a> {
    /// β per step of the episode.
    pub trace: &'a [f32],
    /// Surrounding block.
    pub block: Block<'a>,
}

impl Widget for BetaChart<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let points: Vec<(f64, f64)> = self.trace.iter().enumerate().map(|(i, b)| (i as f64, f64::from(*b))).collect();
        let n = points.len().max(1) as f64;
        let data = Dataset::default().name("β").marker(Marker::Braille).graph_type(GraphType::Line).style(Style::default().fg(Color::Cyan)).data(&points);
        Chart::new(vec![data])
            .block(self.block)
            .legend_position(None)
            .x_axis(Axis::default().title("step").bounds([0.0, n]).labels(vec![Line::from("0"), Line::from(format!("{}", points.len()))]))
            .y_axis(Axis::default().bounds([0.0, 1.0]).labels(vec![Line::from("0"), Line::from("0.5"), Line::from("1")]))
            .render(area, buf);
    }
}

/// Clause weights of a program (Fig. 5.4): one row per clause with a bar (relative to the
/// largest weight), the weight and the clause text.
pub struct ClauseBars<'a> {
    /// (clause text, weight) pairs.
    pub weights: &'a [(String, f32)],
    /// Surrounding block.
    pub block: Block<'a>,
    /// Colours or plain text.
    pub color: bool,
}

/// Width of the bar column of [`ClauseBars`].
pub const BAR_WIDTH: usize = 12;

impl ClauseBars<'_> {
    /// The row of one clause.
    pub fn row(text: &str, weight: f32, max: f32, color: bool) -> Line<'static> {
        let frac = if max > 0.0 && weight.is_finite() { (weight.abs() / max).clamp(0.0, 1.0) } else { 0.0 };
        let filled = (frac * BAR_WIDTH as f32).round() as usize;
        let bar = format!("{}{}", "█".repeat(filled), " ".repeat(BAR_WIDTH - filled));
        let bar_style = if color { Style::default().fg(palette(frac)) } else { Style::default() };
        let bar = if color { bar } else { format!("{}{}", "#".repeat(filled), ".".repeat(BAR_WIDTH - filled)) };
        Line::from(vec![Span::styled(bar, bar_style), Span::raw(format!(" {weight:>6.3} ")), Span::raw(text.to_string())])
    }
}

impl Widget for ClauseBars<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let max = self.weights.iter().map(|(_, w)| w.abs()).filter(|w| w.is_finite()).fold(0.0f32, f32::max);
        let lines: Vec<Line> = if self.weights.is_empty() {
            vec![Line::from("no clauses (no blending program in this stage)")]
        } else {
            self.weights.iter().map(|(t, w)| ClauseBars::row(t, *w, max, self.color)).collect()
        };
        Paragraph::new(lines).block(self.block).render(area, buf);
    }
}

/// A one-line curve of `values` in block characters ▁…█, scaled to their own range, of at most
/// `width` characters (the last values).
pub fn sparkline(values: &[f64], width: usize) -> String {
    const BARS: [char; 8] = ['▁', '▂', '▃', '▄', '▅', '▆', '▇', '█'];
    let tail = &values[values.len().saturating_sub(width)..];
    let (lo, hi) = tail.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(*v), hi.max(*v)));
    tail.iter()
        .map(|v| {
            if hi > lo {
                BARS[(((v - lo) / (hi - lo)) * 7.0).round().clamp(0.0, 7.0) as usize]
            } else {
                BARS[3]
            }
        })
        .collect()
}

/// A line chart of (x, y) points with labelled axes (min and max of each).
pub struct Curve<'a> {
    /// The points.
    pub points: &'a [(f64, f64)],
    /// Surrounding block.
    pub block: Block<'a>,
    /// Line colour.
    pub color: Color,
    /// Name of the x axis.
    pub x_title: &'a str,
}

/// Axis bounds of `values` with a little room (a single value gets ±0.5).
pub fn bounds(values: impl Iterator<Item = f64>) -> [f64; 2] {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if !lo.is_finite() || !hi.is_finite() {
        [0.0, 1.0]
    } else if hi - lo < 1e-9 {
        [lo - 0.5, hi + 0.5]
    } else {
        [lo, hi]
    }
}

/// A short number for axis labels.
pub fn short(v: f64) -> String {
    if v.abs() >= 1e6 {
        format!("{:.1}M", v / 1e6)
    } else if v.abs() >= 1e4 {
        format!("{:.0}k", v / 1e3)
    } else if v.fract() == 0.0 {
        format!("{v:.0}")
    } else if v.abs() >= 10.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.2}")
    }
}

impl Widget for Curve<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        if self.points.is_empty() {
            Paragraph::new("no data yet").block(self.block).render(area, buf);
            return;
        }
        let xb = bounds(self.points.iter().map(|p| p.0));
        let yb = bounds(self.points.iter().map(|p| p.1));
        let data = Dataset::default().marker(Marker::Braille).graph_type(GraphType::Line).style(Style::default().fg(self.color)).data(self.points);
        Chart::new(vec![data])
            .block(self.block)
            .legend_position(None)
            .x_axis(Axis::default().title(self.x_title).bounds(xb).labels(vec![Line::from(short(xb[0])), Line::from(short(xb[1]))]))
            .y_axis(Axis::default().bounds(yb).labels(vec![Line::from(short(yb[0])), Line::from(short(yb[1]))]))
            .render(area, buf);
    }
}

/// The message shown instead of the UI when the terminal is smaller than `min`.
pub fn too_small(area: Rect, buf: &mut Buffer, min: (u16, u16)) {
    let text = vec![
        Line::from("terminal too small"),
        Line::from(format!("{}×{}, need at least {}×{}", area.width, area.height, min.0, min.1)),
        Line::from("q quits"),
    ];
    Paragraph::new(text).style(Style::default().add_modifier(Modifier::BOLD)).render(area, buf);
}
