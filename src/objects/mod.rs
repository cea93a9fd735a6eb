//! Objects from RAM (OCAtari 2.2.1, "ram" mode): the fixed-length slot list OCAtari reports for
//! each game, re-implemented from the 128-byte Atari RAM (reference/atari-objects.md).

pub mod kangaroo;
pub mod seaquest;

/// One detected object, as OCAtari reports it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct GameObject {
    /// OCAtari's class name, e.g. `Player`, `ThrownCoconut`.
    pub category: &'static str,
    /// Top-left x of the bounding box.
    pub x: i32,
    /// Top-left y of the bounding box.
    pub y: i32,
    /// Width.
    pub w: i32,
    /// Height.
    pub h: i32,
    /// Orientation (16-point compass: E = 4, W = 12), for objects that carry one.
    pub orientation: Option<u8>,
    /// Value of value-carrying objects (scores, time, lives, oxygen).
    pub value: Option<i32>,
}

/// Orientation E (facing right).
pub const EAST: u8 = 4;
/// Orientation W (facing left).
pub const WEST: u8 = 12;

/// A game's object detector: keeps the slot list (and the history OCAtari keeps) between
/// detections. `None` is OCAtari's NoObject.
pub trait Detector: Send {
    /// Re-creates the initial slot list (OCAtari's reset) and runs one detection on `ram`.
    fn reset(&mut self, ram: &[u8; 128]);
    /// Runs one detection on the RAM after an agent step.
    fn detect(&mut self, ram: &[u8; 128]);
    /// The current slots, in OCAtari's order (40/43 Kangaroo, 42/45 Seaquest for hud off/on).
    fn slots(&self) -> &[Option<GameObject>];
    /// The detector's whole state (slots and history), for env snapshots.
    fn save(&self) -> serde_json::Value;
    /// Restores a state of [`Detector::save`] of the same game and HUD setting; anything else is
    /// refused with the reason, leaving the detector unchanged.
    fn load(&mut self, state: &serde_json::Value) -> crate::Result<()>;
}

/// A slot as a detector's saved state holds it (the category by name).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct SavedObject {
    category: String,
    x: i32,
    y: i32,
    w: i32,
    h: i32,
    orientation: Option<u8>,
    value: Option<i32>,
}

/// The saved form of a slot list.
pub(crate) fn save_slots(slots: &[Option<GameObject>]) -> Vec<Option<SavedObject>> {
    slots
        .iter()
        .map(|s| {
            s.as_ref().map(|o| SavedObject { category: o.category.to_string(), x: o.x, y: o.y, w: o.w, h: o.h, orientation: o.orientation, value: o.value })
        })
        .collect()
}

/// A slot list from its saved form: `len` slots, each category one of `known` (the game's).
pub(crate) fn load_slots(saved: &[Option<SavedObject>], known: &[&'static str], len: usize) -> crate::Result<Vec<Option<GameObject>>> {
    use crate::Error;
    if saved.len() != len {
        return Err(Error::Snapshot(format!("the detector state has {} slots, expected {len}", saved.len())));
    }
    saved
        .iter()
        .map(|s| {
            let Some(o) = s else { return Ok(None) };
            let category = known
                .iter()
                .copied()
                .find(|c| *c == o.category)
                .ok_or_else(|| Error::Snapshot(format!("the detector state holds an object of unknown category '{}'", o.category)))?;
            Ok(Some(GameObject { category, x: o.x, y: o.y, w: o.w, h: o.h, orientation: o.orientation, value: o.value }))
        })
        .collect()
}

/// Decodes a detector's saved state (its serde form), naming the game on failure.
pub(crate) fn decode_state<T: serde::de::DeserializeOwned>(game: &str, state: &serde_json::Value) -> crate::Result<T> {
    T::deserialize(state).map_err(|e| crate::Error::Snapshot(format!("malformed {game} detector state: {e}")))
}

/// The string literals of the form `"Capitalised"` in the non-test code of a detector's source:
/// its category names (the detectors' unit tests check them against their `CATEGORIES`).
#[cfg(test)]
pub(crate) fn category_literals(source: &str) -> Vec<String> {
    let code = source.split("#[cfg(test)]").next().unwrap_or(source);
    let mut out = Vec::new();
    for line in code.lines().filter(|l| !l.trim_start().starts_with("//")) {
        for (i, part) in line.split('"').enumerate() {
            if i % 2 == 1 && part.starts_with(|c: char| c.is_ascii_uppercase()) && part.chars().all(|c| c.is_ascii_alphabetic()) {
                out.push(part.to_string());
            }
        }
    }
    out
}

/// A game groundrl knows the objects of.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Game {
    /// Kangaroo.
    Kangaroo,
    /// Seaquest.
    Seaquest,
}

impl Game {
    /// The game by name (`kangaroo`, `seaquest`).
    pub fn from_name(name: &str) -> Option<Game> {
        match name.to_ascii_lowercase().as_str() {
            "kangaroo" => Some(Game::Kangaroo),
            "seaquest" => Some(Game::Seaquest),
            _ => None,
        }
    }

    /// The ALE ROM name.
    pub fn rom(&self) -> &'static str {
        match self {
            Game::Kangaroo => "kangaroo",
            Game::Seaquest => "seaquest",
        }
    }

    /// A fresh detector with or without the HUD slots.
    pub fn detector(&self, hud: bool) -> Box<dyn Detector> {
        match self {
            Game::Kangaroo => Box::new(kangaroo::Kangaroo::new(hud)),
            Game::Seaquest => Box::new(seaquest::Seaquest::new(hud)),
        }
    }
}

impl GameObject {
    /// Centre of the bounding box, (x + w/2, y + h/2), as OCAtari computes it.
    pub fn center(&self) -> (f32, f32) {
        (self.x as f32 + self.w as f32 / 2.0, self.y as f32 + self.h as f32 / 2.0)
    }
}

/// One slot as JSON: `{"category", "x", "y", "w", "h", "orientation", "value"}` or
/// `{"category": "NoObject"}` (the format of `groundrl objects`).
pub fn slot_json(slot: &Option<GameObject>) -> serde_json::Value {
    match slot {
        None => serde_json::json!({ "category": "NoObject" }),
        Some(o) => serde_json::json!({
            "category": o.category, "x": o.x, "y": o.y, "w": o.w, "h": o.h,
            "orientation": o.orientation, "value": o.value,
        }),
    }
}

/// The object-centric state Z ∈ R^{E×4} of the thesis (Section 5.1.1) from a slot list: the
/// k-th present object of a category goes to row offset(category) + k, as
/// `[1, centre x, centre y, orientation or value]` (the layout says which); categories the
/// layout does not list are left out, and objects beyond a category's count are dropped.
pub fn state_rows(slots: &[Option<GameObject>], layout: &crate::layout::ObjectLayout) -> Vec<f32> {
    use crate::layout::{Feature, FEATURES};
    let mut state = vec![0f32; layout.num_rows() * FEATURES];
    let mut seen = vec![0usize; layout.categories().len()];
    for o in slots.iter().flatten() {
        let Some(ci) = layout.categories().iter().position(|c| c.name == o.category) else { continue };
        let c = &layout.categories()[ci];
        if seen[ci] >= c.count {
            continue;
        }
        let row = c.offset + seen[ci];
        seen[ci] += 1;
        let (x, y) = o.center();
        let extra = match c.feature {
            Feature::Orientation => o.orientation.map_or(0.0, f32::from),
            Feature::Value => o.value.map_or(0.0, |v| v as f32),
            Feature::None => 0.0,
        };
        state[row * FEATURES..(row + 1) * FEATURES].copy_from_slice(&[1.0, x, y, extra]);
    }
    state
}

/// The `groundrl objects` stream: reads JSON lines each holding a `ram` array of 128 bytes (a
/// line with `"kind": "reset"` starts a new episode, as OCAtari's reset) and writes one line
/// `{"objects": [...]}` per input line, in OCAtari's slot order. Blank lines are skipped.
pub fn run_stream(
    game: Game,
    hud: bool,
    input: impl std::io::BufRead,
    mut output: impl std::io::Write,
) -> crate::Result<usize> {
    use crate::Error;
    let mut det = game.detector(hud);
    let mut n = 0;
    for (i, line) in input.lines().enumerate() {
        let line = line.map_err(|e| Error::Invalid(format!("stdin line {}: {e}", i + 1)))?;
        if line.trim().is_empty() {
            continue;
        }
        let v: serde_json::Value = serde_json::from_str(&line)
            .map_err(|e| Error::Invalid(format!("stdin line {}: not JSON ({e})", i + 1)))?;
        let ram = parse_ram(&v).map_err(|m| Error::Invalid(format!("stdin line {}: {m}", i + 1)))?;
        if v.get("kind").and_then(|k| k.as_str()) == Some("reset") {
            det.reset(&ram);
        } else {
            det.detect(&ram);
        }
        let objects: Vec<serde_json::Value> = det.slots().iter().map(slot_json).collect();
        serde_json::to_writer(&mut output, &serde_json::json!({ "objects": objects }))
            .map_err(|e| Error::Invalid(format!("writing output: {e}")))?;
        output.write_all(b"\n").map_err(|e| Error::Invalid(format!("writing output: {e}")))?;
        n += 1;
    }
    output.flush().map_err(|e| Error::Invalid(format!("writing output: {e}")))?;
    Ok(n)
}

fn parse_ram(v: &serde_json::Value) -> Result<[u8; 128], String> {
    let arr = v.get("ram").and_then(|r| r.as_array()).ok_or("expected a field `ram` with an array of 128 integers")?;
    if arr.len() != 128 {
        return Err(format!("`ram` has {} entries, expected 128", arr.len()));
    }
    let mut ram = [0u8; 128];
    for (i, b) in arr.iter().enumerate() {
        ram[i] = b.as_u64().filter(|b| *b <= 255).ok_or_else(|| format!("`ram[{i}]` is {b}, expected an integer 0–255"))? as u8;
    }
    Ok(ram)
}
