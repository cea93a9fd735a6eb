//! The screen: a status line, the four panels (concepts, game, blending, progress) and the key
//! hints, drawn from an [`App`] alone.

use std::time::Duration;

use ratatui::buffer::Buffer;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Modifier, Style};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Borders, Clear, Paragraph, Widget, Wrap};

use super::app::{App, Panel, Source};
use super::widgets::{action_name, sparkline, too_small, BetaChart, ClauseBars, Curve, FrameView, HeatmapView};

/// The smallest terminal the UI draws into (columns, rows); below it a message is shown.
pub const MIN_SIZE: (u16, u16) = (80, 24);

/// The keys, as the help overlay lists them.
pub const KEYS: &[(&str, &str)] = &[
    ("p / space", "pause or resume training"),
    ("← → (h l)", "previous / next predicate"),
    ("1 2 3 4", "learned / proxy / hand-crafted / side by side"),
    ("tab", "focus the next panel"),
    ("z / enter", "zoom the focused panel (esc: back)"),
    ("s", "save a checkpoint"),
    ("r", "reload the proxies and re-align to them"),
    ("e", "edit the predicate's proxy file in $EDITOR, then reload"),
    ("q / ctrl-c", "stop training (final checkpoint) and quit"),
    ("?", "this help (any key closes it)"),
];

/// `h:mm:ss`.
pub fn clock(d: Duration) -> String {
    let s = d.as_secs();
    format!("{}:{:02}:{:02}", s / 3600, (s / 60) % 60, s % 60)
}

/// The metrics rows of the progress panel: (label, metrics key).
pub const METRIC_ROWS: &[(&str, &str)] = &[
    ("return", "charts/episodic_return"),
    ("goals", "charts/goals"),
    ("SPS", "charts/SPS"),
    ("policy loss", "losses/policy_loss"),
    ("value loss", "losses/value_loss"),
    ("entropy", "losses/entropy"),
    ("blend entropy", "losses/blend_entropy"),
    ("L_CA", "losses/concept_alignment"),
    ("c_CA (annealed)", "losses/concept_alignment_coef"),
    ("β (mean)", "charts/blend_beta"),
];

impl App {
    /// The status line: game, stage, update, steps, elapsed time, ETA, state and the message.
    pub fn status_line(&self) -> Line<'static> {
        let state = if self.failed.is_some() {
            Span::styled(" FAILED ", Style::default().fg(Color::White).bg(Color::Red))
        } else if self.finished {
            Span::styled(" FINISHED ", Style::default().fg(Color::Black).bg(Color::Green))
        } else if self.stopping {
            Span::styled(" STOPPING… ", Style::default().fg(Color::Black).bg(Color::Yellow))
        } else if self.paused {
            Span::styled(" PAUSED ", Style::default().fg(Color::Black).bg(Color::Yellow))
        } else {
            Span::styled(" RUNNING ", Style::default().fg(Color::Black).bg(Color::Green))
        };
        let eta = self.eta().map_or("–".to_string(), clock);
        Line::from(vec![
            Span::styled(format!(" {} stage {} ", self.label.game, self.label.stage), Style::default().add_modifier(Modifier::BOLD)),
            Span::raw(format!(
                "│ update {}/{} │ steps {}/{} │ elapsed {} │ ETA {} ",
                self.update(),
                self.label.total_updates,
                self.global_step(),
                self.label.total_steps,
                clock(self.elapsed),
                eta
            )),
            state,
            Span::raw(format!(" {}", self.message)),
        ])
    }

    /// Points (update, value) of a metrics key over the history.
    pub fn series(&self, key: &str) -> Vec<(f64, f64)> {
        self.history
            .iter()
            .filter_map(|m| {
                let u = m.get("update")?.as_f64()?;
                let v = m.get(key)?.as_f64()?;
                v.is_finite().then_some((u, v))
            })
            .collect()
    }

    fn panel_block(&self, panel: Panel, title: String) -> Block<'static> {
        let style = if self.focus == panel { Style::default().fg(Color::Yellow) } else { Style::default() };
        Block::default().borders(Borders::ALL).border_style(style).title(title)
    }

    /// Draws the whole screen into `buf`.
    pub fn render(&self, area: Rect, buf: &mut Buffer) {
        if area.width < MIN_SIZE.0 || area.height < MIN_SIZE.1 {
            too_small(area, buf, MIN_SIZE);
            return;
        }
        let [status, body, hints] = Layout::vertical([Constraint::Length(1), Constraint::Min(0), Constraint::Length(1)]).areas(area);
        Paragraph::new(self.status_line()).render(status, buf);
        Paragraph::new("? keys │ q quit │ p pause │ ←/→ predicate │ 1-4 source │ tab panel │ z zoom │ s checkpoint │ r reload proxies │ e edit proxy")
            .style(Style::default().fg(Color::DarkGray))
            .render(hints, buf);
        if self.zoom {
            self.render_panel(self.focus, body, buf);
        } else {
            let [top, bottom] = Layout::vertical([Constraint::Percentage(60), Constraint::Percentage(40)]).areas(body);
            // The game frame keeps the screen's 160:210 shape with half blocks.
            let game_w = ((top.height.saturating_sub(2)) as f64 * 2.0 * 160.0 / 210.0).round() as u16 + 2;
            let [concepts, game] = Layout::horizontal([Constraint::Min(0), Constraint::Length(game_w.min(top.width / 3))]).areas(top);
            let [blending, progress] = Layout::horizontal([Constraint::Percentage(50), Constraint::Percentage(50)]).areas(bottom);
            self.render_panel(Panel::Concepts, concepts, buf);
            self.render_panel(Panel::Game, game, buf);
            self.render_panel(Panel::Blending, blending, buf);
            self.render_panel(Panel::Progress, progress, buf);
        }
        if self.help {
            self.render_help(area, buf);
        }
    }

    fn render_panel(&self, panel: Panel, area: Rect, buf: &mut Buffer) {
        match panel {
            Panel::Concepts => self.render_concepts(area, buf),
            Panel::Game => self.render_game(area, buf),
            Panel::Blending => self.render_blending(area, buf),
            Panel::Progress => self.render_progress(area, buf),
        }
    }

    fn render_concepts(&self, area: Rect, buf: &mut Buffer) {
        let snapshot = self.snapshot.as_ref();
        let concepts = snapshot.map_or(&[][..], |s| &s.concepts[..]);
        let Some(concept) = concepts.get(self.predicate) else {
            let block = self.panel_block(Panel::Concepts, " Concepts (Fig. 5.1) ".into());
            let text = if snapshot.is_some() { "no learned spatial predicates in this agent" } else { "waiting for the first snapshot…" };
            Paragraph::new(text).block(block).render(area, buf);
            return;
        };
        let title = format!(" Concepts (Fig. 5.1) │ {} [{}/{}] │ {} ", concept.predicate, self.predicate + 1, concepts.len(), self.source.label());
        let block = self.panel_block(Panel::Concepts, title);
        let inner = block.inner(area);
        block.render(area, buf);
        let objects = snapshot.and_then(|s| s.frame.as_ref()).map_or(&[][..], |f| &f.objects[..]);
        let maps: Vec<(&str, Option<&crate::heatmap::Heatmap>)> = match self.source {
            Source::Learned => vec![("learned", Some(&concept.learned))],
            Source::Proxy => vec![("proxy", concept.proxy.as_ref())],
            Source::Handcrafted => vec![("handcrafted", concept.handcrafted.as_ref())],
            Source::SideBySide => vec![("learned", Some(&concept.learned)), ("proxy", concept.proxy.as_ref()), ("handcrafted", concept.handcrafted.as_ref())],
        };
        let n = maps.len() as u32;
        let areas = Layout::horizontal((0..n).map(|_| Constraint::Ratio(1, n))).spacing(1).split(inner);
        for ((label, map), cell) in maps.into_iter().zip(areas.iter()) {
            let [head, rest] = Layout::vertical([Constraint::Length(1), Constraint::Min(0)]).areas(*cell);
            Paragraph::new(Line::from(Span::styled(label, Style::default().add_modifier(Modifier::BOLD)))).render(head, buf);
            match map {
                Some(map) => (&HeatmapView { map, objects, color: self.color }).render(rest, buf),
                None => Paragraph::new(format!("no {label} valuation for {}", concept.predicate)).wrap(Wrap { trim: true }).render(rest, buf),
            }
        }
    }

    fn render_game(&self, area: Rect, buf: &mut Buffer) {
        let frame = self.snapshot.as_ref().and_then(|s| s.frame.as_ref());
        let title = match frame {
            Some(f) => format!(" Game │ {} │ β {} ", action_name(f.action), f.beta.map_or("–".into(), |b| format!("{b:.2}"))),
            None => " Game ".to_string(),
        };
        let block = self.panel_block(Panel::Game, title);
        let inner = block.inner(area);
        block.render(area, buf);
        match frame {
            Some(frame) => (&FrameView { frame, color: self.color }).render(inner, buf),
            None => Paragraph::new("no frame yet").render(inner, buf),
        }
    }

    fn render_blending(&self, area: Rect, buf: &mut Buffer) {
        let block = self.panel_block(Panel::Blending, " Blending ".into());
        let inner = block.inner(area);
        block.render(area, buf);
        let trace = self.snapshot.as_ref().map_or(&[][..], |s| &s.beta_trace[..]);
        let [chart, bars] = Layout::vertical([Constraint::Percentage(45), Constraint::Percentage(55)]).areas(inner);
        BetaChart { trace, block: Block::default().title(" β over the episode (Fig. 5.3) ") }.render(chart, buf);
        let (policy, blender) = match &self.snapshot {
            Some(s) => (&s.policy_weights[..], &s.blender_weights[..]),
            None => (&[][..], &[][..]),
        };
        let [p, b] = if blender.is_empty() {
            Layout::vertical([Constraint::Min(0), Constraint::Length(2)]).areas(bars)
        } else {
            let pl = policy.len().max(1) as u32;
            let bl = blender.len().max(1) as u32;
            Layout::vertical([Constraint::Ratio(pl, pl + bl), Constraint::Ratio(bl, pl + bl)]).areas(bars)
        };
        let title = |t: &'static str| Block::default().borders(Borders::TOP).title(t);
        ClauseBars { weights: policy, block: title(" policy clause weights (Fig. 5.4) "), color: self.color }.render(p, buf);
        ClauseBars { weights: blender, block: title(" blending clause weights "), color: self.color }.render(b, buf);
    }

    fn render_progress(&self, area: Rect, buf: &mut Buffer) {
        let block = self.panel_block(Panel::Progress, " Progress ".into());
        let inner = block.inner(area);
        block.render(area, buf);
        let rows = METRIC_ROWS.len() as u16;
        let [charts, table] = Layout::vertical([Constraint::Min(4), Constraint::Length(rows)]).areas(inner);
        let [ret, goals] = Layout::horizontal([Constraint::Percentage(50), Constraint::Percentage(50)]).areas(charts);
        let r = self.series("charts/episodic_return");
        let g = self.series("charts/goals");
        Curve { points: &r, block: Block::default().title(" episodic return (x: update) "), color: Color::Green, x_title: "" }.render(ret, buf);
        Curve { points: &g, block: Block::default().title(" goals (x: update) "), color: Color::Magenta, x_title: "" }.render(goals, buf);
        let spark_w = (table.width as usize).saturating_sub(30).max(4);
        let lines: Vec<Line> = METRIC_ROWS
            .iter()
            .map(|(label, key)| {
                let s: Vec<f64> = self.series(key).into_iter().map(|p| p.1).collect();
                let last = s.last().map_or("–".to_string(), |v| format!("{v:.4}"));
                Line::from(vec![
                    Span::raw(format!("{label:<16}{last:>12} ")),
                    Span::styled(sparkline(&s, spark_w), Style::default().fg(Color::Cyan)),
                ])
            })
            .collect();
        Paragraph::new(lines).render(table, buf);
    }

    fn render_help(&self, area: Rect, buf: &mut Buffer) {
        let w = 72.min(area.width);
        let h = (KEYS.len() as u16 + 4).min(area.height);
        let rect = Rect { x: area.x + (area.width - w) / 2, y: area.y + (area.height - h) / 2, width: w, height: h };
        Clear.render(rect, buf);
        let mut lines: Vec<Line> = KEYS.iter().map(|(k, what)| Line::from(format!(" {k:<12} {what}"))).collect();
        lines.push(Line::from(""));
        lines.push(Line::from(" heatmaps: viridis 0 → 1, O marks reference objects"));
        Paragraph::new(lines).block(Block::default().borders(Borders::ALL).title(" keys ")).render(rect, buf);
    }
}

impl Widget for &App {
    fn render(self, area: Rect, buf: &mut Buffer) {
        App::render(self, area, buf);
    }
}
