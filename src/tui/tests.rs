//! Widget and screen tests: render into ratatui buffers (and a `TestBackend` terminal) and check
//! cells, colours and whole screens, from synthetic snapshots (no emulator needed).

use std::time::Duration;

use ratatui::backend::TestBackend;
use ratatui::buffer::Buffer;
use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyModifiers};
use ratatui::layout::Rect;
use ratatui::style::Color;
use ratatui::widgets::{Block, Widget};
use ratatui::Terminal;

use super::app::{Action, App, RunLabel, Source};
use super::widgets::{palette, BetaChart, ClauseBars, Curve, HeatmapView, HALF_BLOCK};
use crate::heatmap::Heatmap;
use crate::objects::GameObject;
use crate::train::{Concept, Event, Frame, Metrics, Snapshot};

fn text(buf: &Buffer) -> String {
    let a = buf.area;
    let mut out = String::new();
    for y in a.y..a.y + a.height {
        let line: String = (a.x..a.x + a.width).map(|x| buf[(x, y)].symbol().to_string()).collect();
        out.push_str(line.trim_end());
        out.push('\n');
    }
    out
}

fn row(buf: &Buffer, y: u16) -> String {
    (buf.area.x..buf.area.x + buf.area.width).map(|x| buf[(x, y)].symbol().to_string()).collect()
}

fn map(cols: usize, rows: usize, values: Vec<f32>, references: Vec<[f32; 2]>) -> Heatmap {
    Heatmap { predicate: "on_ladder".into(), source: "learned".into(), cols, rows, width: 160.0, height: 210.0, values, references }
}

fn obj(category: &'static str, x: i32, y: i32, w: i32, h: i32) -> GameObject {
    GameObject { category, x, y, w, h, orientation: None, value: None }
}

fn key(c: char) -> KeyEvent {
    KeyEvent::new(KeyCode::Char(c), KeyModifiers::NONE)
}

#[test]
fn palette_is_clamped_to_the_unit_interval() {
    assert_eq!(palette(0.0), Color::Rgb(68, 1, 84));
    assert_eq!(palette(1.0), Color::Rgb(253, 231, 37));
    assert_eq!(palette(-3.0), palette(0.0));
    assert_eq!(palette(7.0), palette(1.0));
    assert_eq!(palette(f32::NAN), palette(0.0));
    assert_eq!(palette(0.5), Color::Rgb(33, 145, 140));
}

#[test]
fn heatmap_cells_are_half_blocks_coloured_by_value() {
    // Left column 0, right column 1 in the top row; the reverse below.
    let m = map(2, 2, vec![0.0, 1.0, 1.0, 0.0], vec![]);
    let area = Rect::new(0, 0, 50, 27);
    let mut buf = Buffer::empty(area);
    (&HeatmapView { map: &m, objects: &[], color: true }).render(area, &mut buf);
    // 26 body rows = 52 pixels tall, 40 wide (160:210).
    let tl = &buf[(0, 0)];
    assert_eq!(tl.symbol(), HALF_BLOCK);
    assert_eq!((tl.fg, tl.bg), (palette(0.0), palette(0.0)));
    let tr = &buf[(39, 0)];
    assert_eq!((tr.fg, tr.bg), (palette(1.0), palette(1.0)));
    let bl = &buf[(0, 25)];
    assert_eq!((bl.fg, bl.bg), (palette(1.0), palette(1.0)));
    // Row 12 holds pixels 24 and 25: both in the top half (scene y < 105).
    assert_eq!(buf[(39, 12)].fg, palette(1.0));
    // Row 13 holds pixels 26 and 27: the boundary between the halves, upper top, lower bottom.
    let mid = &buf[(0, 13)];
    assert_eq!((mid.fg, mid.bg), (palette(1.0), palette(1.0)));
    let legend = row(&buf, 26);
    assert!(legend.starts_with("0 "), "{legend}");
    assert!(legend.contains(" 1  O reference"), "{legend}");
    // The legend's ramp: ten cells from palette(0) to palette(1).
    assert_eq!(buf[(2, 26)].bg, palette(0.0));
    assert_eq!(buf[(11, 26)].bg, palette(1.0));
}

#[test]
fn heatmap_marks_references_and_outlines_ladders() {
    let m = map(1, 1, vec![0.25], vec![[136.0, 149.5]]);
    let area = Rect::new(0, 0, 40, 27);
    let mut buf = Buffer::empty(area);
    let ladder = obj("Ladder", 132, 132, 8, 35);
    let view = HeatmapView { map: &m, objects: std::slice::from_ref(&ladder), color: true };
    (&view).render(area, &mut buf);
    let (cx, cy) = view.cell_of(area, 136.0, 149.5).expect("inside");
    assert_eq!(buf[(cx, cy)].symbol(), "O");
    // The ladder's left edge (x = 132 → column 33) is drawn in the ladder's colour.
    let edge = &buf[(33, cy + 2)];
    assert!(edge.fg == super::widgets::object_color("Ladder") || edge.bg == super::widgets::object_color("Ladder"));
    // Far from the ladder the value's colour is untouched.
    assert_eq!(buf[(5, 5)].fg, palette(0.25));
}

#[test]
fn ascii_ramp_without_colour() {
    let m = map(2, 1, vec![0.0, 1.0], vec![]);
    let area = Rect::new(0, 0, 40, 27);
    assert!(HeatmapView::legend(false, 30).to_string().ends_with(" 1  O ref"));
    let mut buf = Buffer::empty(area);
    (&HeatmapView { map: &m, objects: &[], color: false }).render(area, &mut buf);
    assert_eq!(buf[(0, 0)].symbol(), " ");
    assert_eq!(buf[(39, 0)].symbol(), "@");
    assert_eq!(buf[(39, 0)].fg, Color::Reset);
    assert!(row(&buf, 26).contains("0  .:-=+*#%@ 1"), "{}", row(&buf, 26));
}

#[test]
fn beta_chart_has_labelled_axes() {
    let trace: Vec<f32> = (0..50).map(|i| if i < 25 { 0.1 } else { 0.9 }).collect();
    let area = Rect::new(0, 0, 50, 12);
    let mut buf = Buffer::empty(area);
    BetaChart { trace: &trace, block: Block::default().title("beta") }.render(area, &mut buf);
    let t = text(&buf);
    assert!(t.contains("0.5"), "{t}");
    assert!(t.contains("50"), "{t}");
    assert!(t.contains("step"), "{t}");
    // Braille points are drawn in the plot area.
    assert!(t.chars().any(|c| ('\u{2801}'..='\u{28FF}').contains(&c)), "{t}");
}

#[test]
fn curve_labels_its_bounds() {
    let pts = vec![(1.0, 0.0), (2.0, 3.0), (3.0, 12.0)];
    let area = Rect::new(0, 0, 40, 10);
    let mut buf = Buffer::empty(area);
    Curve { points: &pts, block: Block::default(), color: Color::Green, x_title: "update" }.render(area, &mut buf);
    let t = text(&buf);
    assert!(t.contains("12") && t.contains("update"), "{t}");
}

#[test]
fn clause_bars_show_weight_and_text() {
    let w = vec![("up(X) :- on_ladder(P, L).".to_string(), 1.0f32), ("right(X) :- right_of_ladder(P, L).".to_string(), 0.5)];
    let area = Rect::new(0, 0, 70, 3);
    let mut buf = Buffer::empty(area);
    ClauseBars { weights: &w, block: Block::default(), color: true }.render(area, &mut buf);
    let r0 = row(&buf, 0);
    let r1 = row(&buf, 1);
    assert!(r0.starts_with(&"█".repeat(12)), "{r0}");
    assert!(r0.contains(" 1.000 up(X) :- on_ladder(P, L)."), "{r0}");
    assert!(r1.starts_with(&format!("{}{}", "█".repeat(6), " ".repeat(6))), "{r1}");
    assert!(r1.contains("0.500 right(X)"), "{r1}");
    assert_eq!(buf[(0, 0)].fg, palette(1.0));
}

fn metrics(update: u64) -> Metrics {
    let mut m = Metrics::new();
    let u = update as f64;
    m.insert("update".into(), update.into());
    m.insert("global_step".into(), (update * 64).into());
    m.insert("charts/SPS".into(), (100.0 + u).into());
    m.insert("charts/episodic_return".into(), (u * 0.5).into());
    m.insert("charts/goals".into(), (u * 0.1).into());
    for (i, k) in ["losses/policy_loss", "losses/value_loss", "losses/entropy", "losses/blend_entropy", "losses/concept_alignment"].iter().enumerate() {
        m.insert((*k).into(), (1.0 / (u + i as f64)).into());
    }
    m.insert("losses/concept_alignment_coef".into(), (0.3 * 0.9f64.powf(u)).into());
    m.insert("charts/blend_beta".into(), 0.0.into());
    m
}

fn snapshot(update: usize) -> Snapshot {
    let (cols, rows) = (40, 35);
    let learned: Vec<f32> = (0..rows).flat_map(|_| (0..cols).map(|c| c as f32 / (cols - 1) as f32)).collect();
    let proxy: Vec<f32> = (0..rows).flat_map(|r| (0..cols).map(move |c| if c >= 33 && (22..28).contains(&r) { 1.0 } else { 0.0 })).collect();
    let mut l = map(cols, rows, learned, vec![[136.0, 149.5]]);
    let mut p = map(cols, rows, proxy, vec![[136.0, 149.5]]);
    p.source = "proxy".into();
    let mut close = l.clone();
    close.predicate = "close_by_monkey".into();
    l.source = "learned".into();
    let mut rgb = vec![0u8; 210 * 160 * 3];
    for y in 0..210 {
        for x in 0..160 {
            let i = (y * 160 + x) * 3;
            rgb[i] = (x * 255 / 159) as u8;
            rgb[i + 2] = (y * 255 / 209) as u8;
        }
    }
    Snapshot {
        update,
        beta_trace: (0..60).map(|i| i as f32 / 59.0).collect(),
        policy_weights: vec![("up(X) :- on_ladder(P, L).".into(), 0.9), ("right(X) :- left_of_ladder(P, L).".into(), 0.4)],
        blender_weights: vec![("neural_agent :- close_by_monkey(P, M).".into(), 0.7), ("logic_agent :- nothing_around(X).".into(), 0.2)],
        concepts: vec![
            Concept { predicate: "on_ladder".into(), learned: l, proxy: Some(p), handcrafted: None },
            Concept { predicate: "close_by_monkey".into(), learned: close, proxy: None, handcrafted: None },
        ],
        frame: Some(Frame {
            rgb,
            width: 160,
            height: 210,
            objects: vec![obj("Player", 78, 103, 8, 24), obj("Ladder", 132, 132, 8, 35), obj("Platform", 16, 172, 128, 4)],
            action: Some(2),
            beta: Some(0.25),
        }),
    }
}

fn app(color: bool) -> App {
    let label = RunLabel { game: "kangaroo".into(), stage: 1, total_updates: 100, first_update: 0, total_steps: 6400, out: "runs/x".into() };
    let mut app = App::new(label, color);
    for u in 1..=5 {
        app.on_event(Event::Update(metrics(u)));
    }
    app.on_snapshot(snapshot(5));
    app.set_elapsed(Duration::from_secs(50));
    app
}

fn screen(app: &App, w: u16, h: u16) -> Buffer {
    let mut terminal = Terminal::new(TestBackend::new(w, h)).expect("test backend");
    terminal.draw(|f| f.render_widget(app, f.area())).expect("draw");
    terminal.backend().buffer().clone()
}

#[test]
fn status_line_has_stage_steps_elapsed_and_eta() {
    let a = app(true);
    let buf = screen(&a, 160, 50);
    let status = row(&buf, 0);
    assert!(status.contains("kangaroo stage 1"), "{status}");
    assert!(status.contains("update 5/100"), "{status}");
    assert!(status.contains("steps 320/6400"), "{status}");
    assert!(status.contains("elapsed 0:00:50"), "{status}");
    // 95 updates left at 10 s each.
    assert!(status.contains("ETA 0:15:50"), "{status}");
    assert!(status.contains("RUNNING"), "{status}");
}

#[test]
fn keys_drive_the_app() {
    let mut a = app(true);
    assert_eq!(a.predicate_name(), Some("on_ladder"));
    assert_eq!(a.on_key(KeyEvent::new(KeyCode::Right, KeyModifiers::NONE)), None);
    assert_eq!(a.predicate_name(), Some("close_by_monkey"));
    a.on_key(KeyEvent::new(KeyCode::Right, KeyModifiers::NONE));
    assert_eq!(a.predicate_name(), Some("on_ladder"));
    a.on_key(KeyEvent::new(KeyCode::Left, KeyModifiers::NONE));
    assert_eq!(a.predicate_name(), Some("close_by_monkey"));
    // The predicate survives a new snapshot.
    a.on_snapshot(snapshot(6));
    assert_eq!(a.predicate_name(), Some("close_by_monkey"));
    assert_eq!(a.on_key(key('4')), None);
    assert_eq!(a.source, Source::SideBySide);
    assert_eq!(a.on_key(key('p')), Some(Action::Pause));
    a.on_event(Event::Paused);
    assert!(row(&screen(&a, 160, 50), 0).contains("PAUSED"));
    assert_eq!(a.on_key(key('p')), Some(Action::Resume));
    assert_eq!(a.on_key(key('s')), Some(Action::SaveCheckpoint));
    assert_eq!(a.on_key(key('r')), Some(Action::ReloadProxies));
    // Editing: a primitive proxy is refused with the reason, a file proxy is opened.
    a.editable.insert("close_by_monkey".into(), Err("its proxy is a primitive, which cannot be edited".into()));
    a.editable.insert("on_ladder".into(), Ok("/tmp/on_ladder.json".into()));
    assert_eq!(a.on_key(key('e')), None);
    assert!(a.message.contains("primitive"), "{}", a.message);
    a.on_event(Event::Update(metrics(7)));
    assert!(a.message.contains("primitive"), "an update keeps the message: {}", a.message);
    a.on_key(key('l'));
    assert_eq!(a.on_key(key('e')), Some(Action::Edit("/tmp/on_ladder.json".into())));
    a.on_key(key('?'));
    assert!(a.help);
    assert!(text(&screen(&a, 160, 50)).contains("reload the proxies"));
    a.on_key(key('x'));
    assert!(!a.help);
    assert_eq!(a.on_key(KeyEvent::new(KeyCode::Char('c'), KeyModifiers::CONTROL)), Some(Action::Quit));
    assert_eq!(a.on_key(key('q')), None, "a second quit does nothing more");
    assert!(row(&screen(&a, 160, 50), 0).contains("STOPPING"));
    a.on_event(Event::Finished);
    assert!(a.finished);
}

#[test]
fn small_terminal_gets_a_message_and_resizing_works() {
    let a = app(true);
    let mut terminal = Terminal::new(TestBackend::new(60, 20)).expect("test backend");
    terminal.draw(|f| f.render_widget(&a, f.area())).expect("draw");
    let t = text(terminal.backend().buffer());
    assert!(t.contains("terminal too small"), "{t}");
    assert!(t.contains("60×20, need at least 80×24"), "{t}");
    terminal.backend_mut().resize(120, 40);
    terminal.draw(|f| f.render_widget(&a, f.area())).expect("draw");
    let t = text(terminal.backend().buffer());
    assert!(!t.contains("terminal too small"));
    assert!(t.contains("Concepts (Fig. 5.1)"), "{t}");
    // The minimum size draws every panel without panicking.
    let t = text(&screen(&a, 80, 24));
    assert!(t.contains("Blending") && t.contains("Progress"), "{t}");
    // And so do tiny ones.
    for (w, h) in [(1, 1), (0, 0), (79, 24), (200, 3)] {
        screen(&a, w, h);
    }
}

#[test]
fn empty_app_draws_placeholders() {
    let a = App::new(RunLabel { game: "seaquest".into(), stage: 2, ..RunLabel::default() }, true);
    let t = text(&screen(&a, 120, 40));
    assert!(t.contains("waiting for the first snapshot"), "{t}");
    assert!(t.contains("no frame yet"), "{t}");
    assert!(t.contains("no data yet"), "{t}");
}

#[test]
fn side_by_side_shows_all_sources() {
    let mut a = app(true);
    a.on_key(key('4'));
    let t = text(&screen(&a, 160, 50));
    assert!(t.contains("learned") && t.contains("proxy") && t.contains("handcrafted"), "{t}");
    assert!(t.contains("no handcrafted valuation for on_ladder"), "{t}");
    a.on_key(key('3'));
    assert!(text(&screen(&a, 160, 50)).contains("no handcrafted valuation"));
}

/// The whole screen against `tests/snapshots/tui_screen.txt` (the ASCII rendering, so it holds
/// only text). `UPDATE_SNAPSHOTS=1` rewrites it.
#[test]
fn whole_screen_snapshot() {
    let a = app(false);
    let got = text(&screen(&a, 160, 50));
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/snapshots/tui_screen.txt");
    if std::env::var_os("UPDATE_SNAPSHOTS").is_some() {
        std::fs::create_dir_all(path.parent().expect("parent")).expect("mkdir");
        std::fs::write(&path, &got).expect("write snapshot");
    }
    let want = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e} (run with UPDATE_SNAPSHOTS=1)", path.display()));
    if want != got {
        let first = want.lines().zip(got.lines()).position(|(a, b)| a != b);
        panic!("screen differs from {} (first differing line {first:?}):\n{got}", path.display());
    }
}

/// The colour screen of the same state: spot checks of heatmap and frame cells.
#[test]
fn colour_screen_cells() {
    let a = app(true);
    let buf = screen(&a, 160, 50);
    // The concepts panel starts at column 0, its heatmap two rows below the top border + title
    // (status line, border, label): the top-left cell of the learned gradient is 0.
    let cell = &buf[(1, 3)];
    assert_eq!(cell.symbol(), HALF_BLOCK);
    assert_eq!(cell.fg, palette(0.0));
    let t = text(&buf);
    assert!(t.contains("Game │ up │ β 0.25"), "{t}");
    assert!(t.contains("β over the episode (Fig. 5.3)"));
    assert!(t.contains("policy clause weights (Fig. 5.4)"));
    assert!(t.contains("up(X) :- on_ladder(P, L)."));
    assert!(t.contains("neural_agent :- close_by_monkey(P, M)."));
    assert!(t.contains("episodic return") && t.contains("goals (x: update)"));
    for label in ["β (mean)", "policy loss", "value loss", "entropy", "blend entropy", "L_CA", "c_CA (annealed)", "SPS"] {
        assert!(t.contains(label), "{label} missing:\n{t}");
    }
}

#[test]
fn builtin_primitive_proxies_cannot_be_edited() {
    let config = crate::config::Config::builtin("kangaroo").expect("built-in config");
    let e = super::editable_proxies(&config);
    let on_ladder = e.get("on_ladder").expect("on_ladder has a proxy");
    assert!(on_ladder.as_ref().is_err_and(|why| why.contains("primitive")), "{on_ladder:?}");
}
