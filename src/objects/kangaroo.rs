//! Kangaroo objects from RAM, re-implementing OCAtari 2.2.1's `ram`-mode detector as specified in
//! reference/atari-objects.md §3 (slots §3.1, per-slot rules §3.2, HUD §3.3, history §3.5), with
//! the common object model and arithmetic rules of §2.
//! The slot list is fixed-length (40 slots, 43 with HUD) and is kept between detections, because
//! the Child x and the Bell depend on earlier detections.

use super::{Detector, EAST, GameObject, SavedObject, WEST};

/// Number of slots before the HUD slots.
const BASE_SLOTS: usize = 40;
/// Number of HUD slots (Score, Time, Lives).
const HUD_SLOTS: usize = 3;

const SLOT_PLAYER: usize = 0;
const SLOT_CHILD: usize = 1;
const SLOT_MONKEY: usize = 2;
const SLOT_FALLING: usize = 6;
const SLOT_THROWN: usize = 7;
const SLOT_FRUIT: usize = 10;
const SLOT_BELL: usize = 13;
const SLOT_LADDER: usize = 14;
const LADDER_COUNT: usize = 6;
const SLOT_PLATFORM: usize = 20;
const PLATFORM_COUNT: usize = 20;
const SLOT_SCORE: usize = 40;
const SLOT_TIME: usize = 41;
const SLOT_LIVES: usize = 42;

/// Initial Child x after a reset (§3.1, §3.5).
const CHILD_INITIAL_X: i32 = 78;

/// The categories this detector reports (OCAtari's class names).
pub const CATEGORIES: &[&str] =
    &["Player", "Child", "Monkey", "FallingCoconut", "ThrownCoconut", "Fruit", "Bell", "Ladder", "Platform", "Score", "Time", "Lives"];

/// The saved state of a Kangaroo detector.
#[derive(serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct Saved {
    hud: bool,
    slots: Vec<Option<SavedObject>>,
    bell_gone: bool,
}

/// Slot count: 40 without HUD, 43 with.
pub fn slot_count(hud: bool) -> usize {
    if hud {
        BASE_SLOTS + HUD_SLOTS
    } else {
        BASE_SLOTS
    }
}

/// A box (x, y, w, h) of a static table entry.
type Rect = (i32, i32, i32, i32);

/// Level-0 ladders (slots 14–16; 17–19 NoObject).
const LADDERS_L0: &[Rect] = &[(132, 132, 8, 35), (20, 85, 8, 35), (132, 37, 8, 35)];
/// Level-0 platforms (slots 20–23; 24–39 NoObject).
const PLATFORMS_L0: &[Rect] = &[
    (16, 172, 128, 4),
    (16, 28, 128, 4),
    (16, 76, 128, 4),
    (16, 124, 128, 4),
];
/// Level-1 ladders (slots 14–16; 17–19 NoObject).
const LADDERS_L1: &[Rect] = &[(120, 132, 8, 4), (24, 116, 8, 4), (128, 36, 8, 4)];
/// Level-1 platforms (slots 20–37; 38–39 NoObject).
const PLATFORMS_L1: &[Rect] = &[
    (16, 172, 128, 4),
    (16, 28, 128, 4),
    (16, 124, 28, 4),
    (52, 124, 92, 4),
    (16, 76, 60, 4),
    (84, 76, 60, 4),
    (28, 164, 24, 4),
    (112, 84, 24, 4),
    (120, 44, 24, 4),
    (48, 156, 32, 4),
    (76, 148, 32, 4),
    (104, 140, 32, 4),
    (16, 108, 32, 4),
    (56, 100, 20, 4),
    (84, 92, 20, 4),
    (64, 60, 20, 4),
    (92, 52, 20, 4),
    (28, 68, 28, 4),
];
/// Level-2 ladders (slots 14–19).
const LADDERS_L2: &[Rect] = &[
    (20, 36, 8, 28),
    (20, 148, 8, 4),
    (36, 116, 8, 20),
    (104, 36, 8, 20),
    (120, 68, 8, 4),
    (132, 84, 8, 4),
];
/// Level-2 platforms (slots 20–39).
const PLATFORMS_L2: &[Rect] = &[
    (16, 172, 128, 4),
    (16, 28, 128, 4),
    (88, 140, 16, 4),
    (64, 148, 16, 4),
    (100, 116, 16, 4),
    (48, 100, 16, 4),
    (76, 52, 16, 4),
    (80, 36, 16, 4),
    (104, 132, 20, 4),
    (84, 156, 20, 4),
    (124, 124, 20, 4),
    (52, 84, 20, 4),
    (108, 164, 36, 4),
    (16, 108, 80, 4),
    (16, 92, 28, 4),
    (76, 92, 68, 4),
    (16, 140, 32, 4),
    (96, 60, 36, 4),
    (100, 76, 44, 4),
    (60, 44, 12, 4),
];

/// Reads RAM byte `n` as a signed integer (no 8-bit wrap-around, §2.3).
fn r(ram: &[u8; 128], n: usize) -> i32 {
    i32::from(ram[n])
}

/// BCD digit pair d(b) = 10·min(b div 16, 9) + min(b mod 16, 9) (§2.3).
fn d(b: i32) -> i32 {
    10 * (b / 16).min(9) + (b % 16).min(9)
}

/// An object without orientation or value.
fn obj(category: &'static str, x: i32, y: i32, w: i32, h: i32) -> GameObject {
    GameObject {
        category,
        x,
        y,
        w,
        h,
        orientation: None,
        value: None,
    }
}

/// A value-carrying HUD object.
fn hud_obj(category: &'static str, (x, y, w, h): Rect, value: i32) -> GameObject {
    GameObject {
        category,
        x,
        y,
        w,
        h,
        orientation: None,
        value: Some(value),
    }
}

/// OCAtari's Kangaroo detector.
///
/// Holds the fixed-length slot list (`None` = NoObject) and the history OCAtari keeps between
/// detections: the Child's x (kept in its slot) and the "bell gone" flag (§3.5).
#[derive(Debug, Clone)]
pub struct Kangaroo {
    /// Whether the HUD slots (Score, Time, Lives) are reported.
    hud: bool,
    /// The current slot list, `slot_count(hud)` long.
    slots: Vec<Option<GameObject>>,
    /// Set once r[41] = 128 has been seen; cleared only by a reset.
    bell_gone: bool,
}

impl Kangaroo {
    /// A detector holding the initial slot list (§3.1); no detection has run yet.
    pub fn new(hud: bool) -> Kangaroo {
        Kangaroo {
            hud,
            slots: Self::initial_slots(hud),
            bell_gone: false,
        }
    }

    /// The initial list OCAtari creates at reset (§3.1 "Initial list").
    fn initial_slots(hud: bool) -> Vec<Option<GameObject>> {
        let mut slots = vec![None; slot_count(hud)];
        slots[SLOT_PLAYER] = Some(GameObject {
            orientation: Some(WEST),
            ..obj("Player", 78, 103, 8, 24)
        });
        slots[SLOT_CHILD] = Some(obj("Child", CHILD_INITIAL_X, 12, 8, 15));
        slots[SLOT_BELL] = Some(obj("Bell", 126, 173, 6, 11));
        if hud {
            slots[SLOT_SCORE] = Some(hud_obj("Score", (129, 183, 15, 7), 0));
            slots[SLOT_TIME] = Some(hud_obj("Time", (80, 191, 15, 5), 20));
            slots[SLOT_LIVES] = Some(hud_obj("Lives", (16, 183, 12, 7), 2));
        }
        slots
    }

    /// Player (slot 0): always present; height and orientation from the pose byte r[18].
    fn player(ram: &[u8; 128]) -> GameObject {
        let p = r(ram, 18);
        let h = match p {
            20 | 28 => 16,
            66 | 74 => 15,
            65 | 73 => 23,
            _ => 24,
        };
        let orientation = if matches!(p, 8 | 9 | 28 | 73 | 74) {
            EAST
        } else {
            WEST
        };
        GameObject {
            orientation: Some(orientation),
            ..obj("Player", r(ram, 17) + 15, 8 * r(ram, 16) + 4, 8, h)
        }
    }

    /// Child x (slot 1): moves to r[83] + 15 when r[16] > 3 or r[68] = n, else keeps `prev_x`.
    fn child_x(ram: &[u8; 128], prev_x: i32) -> i32 {
        let moved = r(ram, 83) + 15;
        if r(ram, 16) > 3 {
            return moved;
        }
        let absent: i32 = (42..45).map(|b| i32::from(ram[b] >= 128)).sum();
        let n = absent.max(1);
        if r(ram, 68) == n { moved } else { prev_x }
    }

    /// Monkey i (slots 2–5): row r[11 − i], x r[15 − i]; absent when the row is 255 or 127.
    fn monkey(ram: &[u8; 128], i: usize) -> Option<GameObject> {
        let row = r(ram, 11 - i);
        if row == 255 || row == 127 {
            return None;
        }
        Some(obj("Monkey", r(ram, 15 - i) + 16, 8 * row + 5, 6, 15))
    }

    /// FallingCoconut (slot 6): present when r[33] ≠ 255.
    fn falling_coconut(ram: &[u8; 128]) -> Option<GameObject> {
        let row = r(ram, 33);
        if row == 255 {
            return None;
        }
        let y = 8 * (row - 22 * r(ram, 36)) + 9;
        Some(obj("FallingCoconut", r(ram, 34) + 14, y, 2, 3))
    }

    /// ThrownCoconut i (slots 7–9): present when r[25 + i] ≠ 255.
    fn thrown_coconut(ram: &[u8; 128], i: usize) -> Option<GameObject> {
        let row = r(ram, 25 + i);
        if row == 255 {
            return None;
        }
        Some(obj("ThrownCoconut", r(ram, 28 + i) + 15, 8 * row + 1, 2, 3))
    }

    /// Fruit i (slots 10–12): kind v = r[42 + i] (absent when v ≥ 128), two position banks.
    fn fruit(ram: &[u8; 128], i: usize) -> Option<GameObject> {
        let v = r(ram, 42 + i);
        if v >= 128 {
            return None;
        }
        let (w, h) = match v % 4 {
            0 => (7, 11),
            1 => (7, 9),
            _ => (8, 11),
        };
        let y_row = if ram[87] == ram[86] {
            r(ram, 84 + i)
        } else {
            r(ram, 85 + i)
        };
        let x_byte = if ram[92] == ram[91] {
            r(ram, 89 + i)
        } else {
            r(ram, 90 + i)
        };
        Some(obj("Fruit", x_byte + 15, 8 * y_row + 4, w, h))
    }

    /// Bell (slot 13), with the "bell gone" history (§3.2, §3.5).
    fn update_bell(&mut self, ram: &[u8; 128]) {
        if ram[41] == 128 {
            self.slots[SLOT_BELL] = None;
            self.bell_gone = true;
            return;
        }
        let x = match ram[36] {
            0 => 93,
            1 => 31,
            2 => 130,
            // L ≥ 3: the slot keeps what it had before.
            _ => return,
        };
        if !self.bell_gone {
            self.slots[SLOT_BELL] = Some(obj("Bell", x, 36, 6, 11));
        }
    }

    /// Ladders (slots 14–19) and platforms (slots 20–39) from the static table of level r[36].
    fn update_layout(&mut self, ram: &[u8; 128]) {
        let (ladders, platforms) = match ram[36] {
            0 => (LADDERS_L0, PLATFORMS_L0),
            1 => (LADDERS_L1, PLATFORMS_L1),
            _ => (LADDERS_L2, PLATFORMS_L2),
        };
        for k in 0..LADDER_COUNT {
            self.slots[SLOT_LADDER + k] = ladders
                .get(k)
                .map(|&(x, y, w, h)| obj("Ladder", x, y, w, h));
        }
        for k in 0..PLATFORM_COUNT {
            self.slots[SLOT_PLATFORM + k] = platforms
                .get(k)
                .map(|&(x, y, w, h)| obj("Platform", x, y, w, h));
        }
    }

    /// Score (slot 40): BCD value; x and w grow with the number of digits.
    fn score(ram: &[u8; 128]) -> GameObject {
        let s = 10000 * d(r(ram, 39)) + 100 * d(r(ram, 40));
        let (x, w) = if s < 100 {
            (129, 15)
        } else if s < 1000 {
            (121, 23)
        } else if s < 10000 {
            (113, 31)
        } else if s < 100000 {
            (105, 39)
        } else {
            (97, 47)
        };
        hud_obj("Score", (x, 183, w, 7), s)
    }

    /// Time (slot 41): 100·d(r[59]) when r[59] ≤ 32, else r[59] − 160.
    fn time(ram: &[u8; 128]) -> GameObject {
        let t = r(ram, 59);
        let value = if t <= 32 { 100 * d(t) } else { t - 160 };
        hud_obj("Time", (80, 191, 15, 5), value)
    }

    /// Lives (slot 42): present when r[45] > 0, w = 4 + 8·(r[45] − 1), value r[45].
    fn lives(ram: &[u8; 128]) -> Option<GameObject> {
        let n = r(ram, 45);
        if n == 0 {
            return None;
        }
        Some(hud_obj("Lives", (16, 183, 4 + 8 * (n - 1), 7), n))
    }
}

impl Detector for Kangaroo {
    fn reset(&mut self, ram: &[u8; 128]) {
        self.slots = Self::initial_slots(self.hud);
        self.bell_gone = false;
        self.detect(ram);
    }

    fn detect(&mut self, ram: &[u8; 128]) {
        self.slots[SLOT_PLAYER] = Some(Self::player(ram));

        let prev_child_x = self.slots[SLOT_CHILD]
            .as_ref()
            .map_or(CHILD_INITIAL_X, |c| c.x);
        let child_x = Self::child_x(ram, prev_child_x);
        self.slots[SLOT_CHILD] = Some(obj("Child", child_x, 12, 8, 15));

        for i in 0..4 {
            self.slots[SLOT_MONKEY + i] = Self::monkey(ram, i);
        }
        self.slots[SLOT_FALLING] = Self::falling_coconut(ram);
        for i in 0..3 {
            self.slots[SLOT_THROWN + i] = Self::thrown_coconut(ram, i);
        }
        for i in 0..3 {
            self.slots[SLOT_FRUIT + i] = Self::fruit(ram, i);
        }
        self.update_bell(ram);
        self.update_layout(ram);

        if self.hud {
            self.slots[SLOT_SCORE] = Some(Self::score(ram));
            self.slots[SLOT_TIME] = Some(Self::time(ram));
            self.slots[SLOT_LIVES] = Self::lives(ram);
        }
    }

    fn slots(&self) -> &[Option<GameObject>] {
        &self.slots
    }

    fn save(&self) -> serde_json::Value {
        let saved = Saved { hud: self.hud, slots: super::save_slots(&self.slots), bell_gone: self.bell_gone };
        serde_json::to_value(saved).unwrap_or(serde_json::Value::Null)
    }

    fn load(&mut self, state: &serde_json::Value) -> crate::Result<()> {
        let saved: Saved = super::decode_state("kangaroo", state)?;
        if saved.hud != self.hud {
            return Err(crate::Error::Snapshot(format!("the kangaroo detector state has hud {}, this env hud {}", saved.hud, self.hud)));
        }
        self.slots = super::load_slots(&saved.slots, CATEGORIES, slot_count(self.hud))?;
        self.bell_gone = saved.bell_gone;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn categories_list_every_reported_class() {
        for c in crate::objects::category_literals(include_str!("kangaroo.rs")) {
            assert!(CATEGORIES.contains(&c.as_str()), "{c} is missing from CATEGORIES");
        }
    }

    #[test]
    fn saved_state_round_trips_with_its_history() {
        let mut ram = base_ram();
        ram[41] = 128; // the bell is gone
        let k = detected(&ram, true);
        assert!(k.bell_gone);
        let mut fresh = Kangaroo::new(true);
        fresh.load(&k.save()).unwrap();
        assert_eq!(fresh.slots(), k.slots());
        assert!(fresh.bell_gone);
        let err = Kangaroo::new(false).load(&k.save()).unwrap_err().to_string();
        assert!(err.contains("hud true"), "{err}");
        let mut bad = k.save();
        bad["slots"][0]["category"] = "Monkee".into();
        assert!(fresh.load(&bad).unwrap_err().to_string().contains("unknown category 'Monkee'"));
        assert!(fresh.load(&serde_json::json!({"hud": true})).unwrap_err().to_string().contains("malformed kangaroo detector state"));
    }

    /// A RAM image with every optional object absent, level 0, player on the bottom floor.
    fn base_ram() -> [u8; 128] {
        let mut ram = [0u8; 128];
        ram[8..=11].fill(255); // monkeys absent
        ram[25..=27].fill(255); // thrown coconuts absent
        ram[33] = 255; // falling coconut absent
        ram[42..=44].fill(128); // fruits absent
        ram[16] = 18;
        ram[17] = 8;
        ram[45] = 2;
        ram[59] = 0x20;
        ram
    }

    fn detected(ram: &[u8; 128], hud: bool) -> Kangaroo {
        let mut k = Kangaroo::new(hud);
        k.reset(ram);
        k
    }

    fn slot(k: &Kangaroo, i: usize) -> GameObject {
        k.slots()[i].clone().expect("slot should hold an object")
    }

    fn rect(o: &GameObject) -> Rect {
        (o.x, o.y, o.w, o.h)
    }

    #[test]
    fn slot_counts() {
        assert_eq!(slot_count(false), 40);
        assert_eq!(slot_count(true), 43);
        assert_eq!(Kangaroo::new(false).slots().len(), 40);
        assert_eq!(Kangaroo::new(true).slots().len(), 43);
        let ram = base_ram();
        assert_eq!(detected(&ram, false).slots().len(), 40);
        assert_eq!(detected(&ram, true).slots().len(), 43);
    }

    #[test]
    fn initial_list_before_detection() {
        let k = Kangaroo::new(true);
        assert_eq!(rect(&slot(&k, 0)), (78, 103, 8, 24));
        assert_eq!(rect(&slot(&k, 1)), (78, 12, 8, 15));
        assert!(k.slots()[2..13].iter().all(Option::is_none));
        assert_eq!(rect(&slot(&k, 13)), (126, 173, 6, 11));
        assert!(k.slots()[14..40].iter().all(Option::is_none));
        assert_eq!(slot(&k, 40).value, Some(0));
        assert_eq!((slot(&k, 40).x, slot(&k, 40).y), (129, 183));
        assert_eq!(slot(&k, 41).value, Some(20));
        assert_eq!((slot(&k, 41).x, slot(&k, 41).y), (80, 191));
        assert_eq!((slot(&k, 42).x, slot(&k, 42).y), (16, 183));
    }

    #[test]
    fn player_geometry_and_pose() {
        let cases: &[(u8, i32, u8)] = &[
            (0, 24, WEST),
            (8, 24, EAST),
            (9, 24, EAST),
            (20, 16, WEST),
            (28, 16, EAST),
            (66, 15, WEST),
            (74, 15, EAST),
            (65, 23, WEST),
            (73, 23, EAST),
            (39, 24, WEST),
            (47, 24, WEST),
            (255, 24, WEST),
        ];
        for &(p, h, orient) in cases {
            let mut ram = base_ram();
            ram[16] = 12;
            ram[17] = 65;
            ram[18] = p;
            let k = detected(&ram, false);
            let pl = slot(&k, 0);
            assert_eq!(pl.category, "Player");
            assert_eq!(rect(&pl), (80, 100, 8, h), "pose {p}");
            assert_eq!(pl.orientation, Some(orient), "pose {p}");
            assert_eq!(pl.value, None);
        }
        // No 8-bit wrap: row 255 gives y = 2044, x byte 250 gives x = 265.
        let mut ram = base_ram();
        ram[16] = 255;
        ram[17] = 250;
        let pl = slot(&detected(&ram, false), 0);
        assert_eq!((pl.x, pl.y), (265, 2044));
    }

    #[test]
    fn monkeys_present_and_absent() {
        let mut ram = base_ram();
        ram[11] = 3; // monkey 0 row
        ram[15] = 100; // monkey 0 x
        ram[10] = 127; // monkey 1 absent
        ram[9] = 0; // monkey 2 row 0 is present
        ram[13] = 7; // monkey 2 x
        ram[8] = 255; // monkey 3 absent
        let k = detected(&ram, false);
        let m0 = slot(&k, 2);
        assert_eq!(m0.category, "Monkey");
        assert_eq!(rect(&m0), (116, 29, 6, 15));
        assert_eq!(m0.orientation, None);
        assert!(k.slots()[3].is_none());
        assert_eq!(rect(&slot(&k, 4)), (23, 5, 6, 15));
        assert!(k.slots()[5].is_none());
    }

    #[test]
    fn monkey_disappears_after_being_present() {
        let mut ram = base_ram();
        ram[11] = 10;
        let mut k = detected(&ram, false);
        assert!(k.slots()[2].is_some());
        ram[11] = 127;
        k.detect(&ram);
        assert!(k.slots()[2].is_none());
    }

    #[test]
    fn falling_coconut() {
        let mut ram = base_ram();
        let k = detected(&ram, false);
        assert!(k.slots()[6].is_none());
        ram[33] = 5;
        ram[34] = 60;
        let c = slot(&detected(&ram, false), 6);
        assert_eq!(c.category, "FallingCoconut");
        assert_eq!(rect(&c), (74, 49, 2, 3));
        // Level term: y = 8·(r[33] − 22·r[36]) + 9, with no wrap (may go negative).
        ram[36] = 1;
        assert_eq!(slot(&detected(&ram, false), 6).y, 8 * (5 - 22) + 9);
        ram[33] = 30;
        assert_eq!(slot(&detected(&ram, false), 6).y, 8 * (30 - 22) + 9);
    }

    #[test]
    fn thrown_coconuts() {
        let mut ram = base_ram();
        ram[25] = 10;
        ram[28] = 40;
        ram[27] = 0;
        ram[30] = 120;
        let k = detected(&ram, false);
        let c0 = slot(&k, 7);
        assert_eq!(c0.category, "ThrownCoconut");
        assert_eq!(rect(&c0), (55, 81, 2, 3));
        assert!(k.slots()[8].is_none());
        assert_eq!(rect(&slot(&k, 9)), (135, 1, 2, 3));
    }

    #[test]
    fn fruit_sizes_by_kind() {
        let expected = [(7, 11), (7, 9), (8, 11), (8, 11)];
        for v in [0u8, 1, 2, 3, 4, 5, 6, 7, 125, 126, 127] {
            let mut ram = base_ram();
            ram[42] = v;
            let f = slot(&detected(&ram, false), 10);
            assert_eq!(f.category, "Fruit");
            assert_eq!((f.w, f.h), expected[usize::from(v % 4)], "v {v}");
        }
        let mut ram = base_ram();
        ram[43] = 128;
        ram[44] = 200;
        let k = detected(&ram, false);
        assert!(k.slots()[10..13].iter().all(Option::is_none));
    }

    #[test]
    fn fruit_banks() {
        let mut ram = base_ram();
        ram[42] = 0;
        ram[43] = 1;
        ram[44] = 2;
        for (i, b) in (84..=88).enumerate() {
            ram[b] = 10 + i as u8; // rows 10..14
        }
        for (i, b) in (89..=92).enumerate() {
            ram[b] = 50 + 10 * i as u8; // x bytes 50, 60, 70, 80
        }
        // Bank selectors equal: rows r[84+i], x r[89+i].
        ram[86] = 12;
        ram[87] = 12;
        ram[91] = 70;
        ram[92] = 70;
        let k = detected(&ram, false);
        let f: Vec<Rect> = (10..13).map(|s| rect(&slot(&k, s))).collect();
        assert_eq!(f[0], (65, 8 * 10 + 4, 7, 11));
        assert_eq!(f[1], (75, 8 * 11 + 4, 7, 9));
        assert_eq!(f[2], (85, 8 * 12 + 4, 8, 11));
        // Selectors differ: rows r[85+i], x r[90+i].
        ram[87] = 13;
        ram[92] = 80;
        let k = detected(&ram, false);
        let f: Vec<Rect> = (10..13).map(|s| rect(&slot(&k, s))).collect();
        assert_eq!(f[0], (60 + 15, 8 * 11 + 4, 7, 11));
        assert_eq!(f[1], (70 + 15, 8 * 12 + 4, 7, 9));
        assert_eq!(f[2], (80 + 15, 8 * 13 + 4, 8, 11));
        // Only the y selector differs.
        ram[92] = 70;
        let k = detected(&ram, false);
        assert_eq!(rect(&slot(&k, 10)), (65, 8 * 11 + 4, 7, 11));
    }

    fn layout(k: &Kangaroo) -> Vec<Option<(&'static str, Rect)>> {
        k.slots()[14..40]
            .iter()
            .map(|s| s.as_ref().map(|o| (o.category, rect(o))))
            .collect()
    }

    #[test]
    fn level0_layout() {
        let k = detected(&base_ram(), false);
        let l = layout(&k);
        assert_eq!(l[0], Some(("Ladder", (132, 132, 8, 35))));
        assert_eq!(l[1], Some(("Ladder", (20, 85, 8, 35))));
        assert_eq!(l[2], Some(("Ladder", (132, 37, 8, 35))));
        assert!(l[3..6].iter().all(Option::is_none));
        assert_eq!(l[6], Some(("Platform", (16, 172, 128, 4))));
        assert_eq!(l[7], Some(("Platform", (16, 28, 128, 4))));
        assert_eq!(l[8], Some(("Platform", (16, 76, 128, 4))));
        assert_eq!(l[9], Some(("Platform", (16, 124, 128, 4))));
        assert!(l[10..].iter().all(Option::is_none));
    }

    #[test]
    fn level1_layout() {
        let mut ram = base_ram();
        ram[36] = 1;
        let k = detected(&ram, false);
        assert_eq!(rect(&slot(&k, 14)), (120, 132, 8, 4));
        assert_eq!(rect(&slot(&k, 16)), (128, 36, 8, 4));
        assert!(k.slots()[17..20].iter().all(Option::is_none));
        assert_eq!(rect(&slot(&k, 20)), (16, 172, 128, 4));
        assert_eq!(rect(&slot(&k, 23)), (52, 124, 92, 4));
        assert_eq!(rect(&slot(&k, 30)), (76, 148, 32, 4));
        assert_eq!(slot(&k, 37).category, "Platform");
        assert_eq!(rect(&slot(&k, 37)), (28, 68, 28, 4));
        assert!(k.slots()[38..40].iter().all(Option::is_none));
        assert_eq!(PLATFORMS_L1.len(), 18);
    }

    #[test]
    fn level2_layout_for_other_level_bytes() {
        for level in [2u8, 3, 7, 255] {
            let mut ram = base_ram();
            ram[36] = level;
            let k = detected(&ram, false);
            assert!(
                k.slots()[14..40].iter().all(Option::is_some),
                "level {level}"
            );
            assert_eq!(slot(&k, 14).category, "Ladder");
            assert_eq!(rect(&slot(&k, 14)), (20, 36, 8, 28));
            assert_eq!(rect(&slot(&k, 19)), (132, 84, 8, 4));
            assert_eq!(slot(&k, 20).category, "Platform");
            assert_eq!(rect(&slot(&k, 27)), (80, 36, 16, 4));
            assert_eq!(rect(&slot(&k, 33)), (16, 108, 80, 4));
            assert_eq!(slot(&k, 39).category, "Platform");
            assert_eq!(rect(&slot(&k, 39)), (60, 44, 12, 4));
        }
    }

    #[test]
    fn layout_follows_level_changes() {
        let mut ram = base_ram();
        ram[36] = 2;
        let mut k = detected(&ram, false);
        assert!(k.slots()[39].is_some());
        ram[36] = 0;
        k.detect(&ram);
        assert_eq!(layout(&k), layout(&detected(&ram, false)));
        assert!(k.slots()[17].is_none() && k.slots()[39].is_none());
    }

    #[test]
    fn bell_position_per_level() {
        for (level, x) in [(0u8, 93), (1, 31), (2, 130)] {
            let mut ram = base_ram();
            ram[36] = level;
            let b = slot(&detected(&ram, false), 13);
            assert_eq!(b.category, "Bell");
            assert_eq!(rect(&b), (x, 36, 6, 11));
        }
    }

    #[test]
    fn bell_keeps_previous_state_at_high_levels() {
        // First detection at L ≥ 3 keeps the initial bell.
        let mut ram = base_ram();
        ram[36] = 3;
        let mut k = detected(&ram, false);
        assert_eq!(rect(&slot(&k, 13)), (126, 173, 6, 11));
        // A bell seen at level 1 keeps its position when the level byte becomes ≥ 3.
        ram[36] = 1;
        k.detect(&ram);
        assert_eq!(rect(&slot(&k, 13)), (31, 36, 6, 11));
        ram[36] = 5;
        k.detect(&ram);
        assert_eq!(rect(&slot(&k, 13)), (31, 36, 6, 11));
        // Back to a low level: recomputed.
        ram[36] = 2;
        k.detect(&ram);
        assert_eq!(rect(&slot(&k, 13)), (130, 36, 6, 11));
    }

    #[test]
    fn bell_gone_until_reset() {
        let mut ram = base_ram();
        let mut k = detected(&ram, false);
        assert!(k.slots()[13].is_some());
        ram[41] = 128;
        k.detect(&ram);
        assert!(k.slots()[13].is_none());
        // r[41] changes back, level changes: stays gone.
        ram[41] = 0;
        k.detect(&ram);
        assert!(k.slots()[13].is_none());
        ram[36] = 1;
        k.detect(&ram);
        assert!(k.slots()[13].is_none());
        ram[36] = 4;
        k.detect(&ram);
        assert!(k.slots()[13].is_none());
        // Reset clears the flag.
        ram[36] = 0;
        k.reset(&ram);
        assert_eq!(rect(&slot(&k, 13)), (93, 36, 6, 11));
        // r[41] = 128 on the reset detection itself removes the bell at once.
        ram[41] = 128;
        k.reset(&ram);
        assert!(k.slots()[13].is_none());
        // At L ≥ 3, r[41] = 128 still removes it.
        ram[36] = 3;
        ram[41] = 0;
        k.reset(&ram);
        assert!(k.slots()[13].is_some());
        ram[41] = 128;
        k.detect(&ram);
        assert!(k.slots()[13].is_none());
    }

    #[test]
    fn child_moves_when_player_low() {
        let mut ram = base_ram();
        ram[16] = 4;
        ram[83] = 40;
        ram[68] = 0;
        let c = slot(&detected(&ram, false), 1);
        assert_eq!(c.category, "Child");
        assert_eq!(rect(&c), (55, 12, 8, 15));
    }

    #[test]
    fn child_x_history() {
        let mut ram = base_ram();
        // Player near the top, all fruits absent → n = 3; r[68] = 0 ≠ 3: keep initial 78.
        ram[16] = 3;
        ram[83] = 40;
        ram[68] = 0;
        let mut k = detected(&ram, false);
        assert_eq!(slot(&k, 1).x, 78);
        // r[68] = n = 3: moves.
        ram[68] = 3;
        k.detect(&ram);
        assert_eq!(slot(&k, 1).x, 55);
        // r[83] changes but r[68] ≠ n: keeps previous x 55.
        ram[83] = 90;
        ram[68] = 1;
        k.detect(&ram);
        assert_eq!(slot(&k, 1).x, 55);
        ram[16] = 0;
        k.detect(&ram);
        assert_eq!(slot(&k, 1).x, 55);
        // Player row > 3: moves regardless of r[68].
        ram[16] = 4;
        k.detect(&ram);
        assert_eq!(slot(&k, 1).x, 105);
        // Reset restores the initial 78 as "previous".
        ram[16] = 2;
        ram[83] = 10;
        k.reset(&ram);
        assert_eq!(slot(&k, 1).x, 78);
    }

    #[test]
    fn child_n_counts_absent_fruits_with_minimum_one() {
        let mut ram = base_ram();
        ram[16] = 1;
        ram[83] = 20;
        // All fruits present → n = 0 → 1.
        ram[42] = 0;
        ram[43] = 1;
        ram[44] = 2;
        ram[68] = 0;
        assert_eq!(slot(&detected(&ram, false), 1).x, 78);
        ram[68] = 1;
        assert_eq!(slot(&detected(&ram, false), 1).x, 35);
        // One fruit absent (bit 7 set) → n = 1.
        ram[43] = 0x81;
        assert_eq!(slot(&detected(&ram, false), 1).x, 35);
        // Two absent → n = 2.
        ram[44] = 255;
        assert_eq!(slot(&detected(&ram, false), 1).x, 78);
        ram[68] = 2;
        assert_eq!(slot(&detected(&ram, false), 1).x, 35);
    }

    #[test]
    fn hud_score() {
        let cases: &[(u8, u8, i32, i32, i32)] = &[
            (0x00, 0x00, 0, 129, 15),
            (0x00, 0x01, 100, 121, 23),
            (0x00, 0x09, 900, 121, 23),
            (0x00, 0x10, 1000, 113, 31),
            (0x00, 0x99, 9900, 113, 31),
            (0x01, 0x00, 10000, 105, 39),
            (0x09, 0x99, 99900, 105, 39),
            (0x10, 0x00, 100000, 97, 47),
            (0x99, 0x99, 999900, 97, 47),
            // Non-BCD nibbles clamp to 9.
            (0xFF, 0xAB, 999900, 97, 47),
            (0x0A, 0x00, 90000, 105, 39),
        ];
        for &(hi, lo, value, x, w) in cases {
            let mut ram = base_ram();
            ram[39] = hi;
            ram[40] = lo;
            let s = slot(&detected(&ram, true), 40);
            assert_eq!(s.category, "Score");
            assert_eq!(s.value, Some(value), "{hi:#x} {lo:#x}");
            assert_eq!(rect(&s), (x, 183, w, 7), "{hi:#x} {lo:#x}");
            assert_eq!(s.orientation, None);
        }
    }

    #[test]
    fn hud_time() {
        let cases: &[(u8, i32)] = &[
            (0x20, 2000),
            (0x19, 1900),
            (0x10, 1000),
            (0x05, 500),
            (0x00, 0),
            (0x1F, 1900), // low nibble clamps to 9
            (32, 2000),
            (33, 33 - 160),
            (165, 5),
            (169, 9),
            (255, 95),
        ];
        for &(t, value) in cases {
            let mut ram = base_ram();
            ram[59] = t;
            let o = slot(&detected(&ram, true), 41);
            assert_eq!(o.category, "Time");
            assert_eq!(o.value, Some(value), "r[59] = {t}");
            assert_eq!(rect(&o), (80, 191, 15, 5));
        }
    }

    #[test]
    fn hud_lives() {
        for (n, w) in [(1u8, 4), (2, 12), (3, 20), (255, 2036)] {
            let mut ram = base_ram();
            ram[45] = n;
            let l = slot(&detected(&ram, true), 42);
            assert_eq!(l.category, "Lives");
            assert_eq!(rect(&l), (16, 183, w, 7));
            assert_eq!(l.value, Some(i32::from(n)));
        }
        let mut ram = base_ram();
        ram[45] = 0;
        let mut k = detected(&ram, true);
        assert!(k.slots()[42].is_none());
        ram[45] = 1;
        k.detect(&ram);
        assert_eq!(rect(&slot(&k, 42)), (16, 183, 4, 7));
    }

    #[test]
    fn values_and_orientations_only_where_expected() {
        let mut ram = base_ram();
        ram[11] = 3;
        ram[33] = 4;
        ram[25] = 4;
        ram[42] = 1;
        let k = detected(&ram, true);
        for (i, s) in k.slots().iter().enumerate() {
            let Some(o) = s else { continue };
            assert_eq!(o.orientation.is_some(), i == 0, "slot {i}");
            assert_eq!(o.value.is_some(), i >= 40, "slot {i}");
        }
    }

    #[test]
    fn hud_off_is_prefix_of_hud_on() {
        let mut rams = Vec::new();
        let mut ram = base_ram();
        rams.push(ram);
        ram[16] = 2;
        ram[11] = 6;
        ram[15] = 30;
        ram[33] = 9;
        ram[34] = 77;
        ram[26] = 8;
        ram[29] = 44;
        ram[42] = 1;
        ram[44] = 3;
        ram[36] = 1;
        ram[68] = 1;
        ram[83] = 60;
        ram[39] = 0x12;
        ram[40] = 0x34;
        rams.push(ram);
        ram[41] = 128;
        ram[36] = 2;
        ram[68] = 3;
        rams.push(ram);
        ram[41] = 0;
        ram[36] = 9;
        ram[16] = 10;
        rams.push(ram);

        let mut off = Kangaroo::new(false);
        let mut on = Kangaroo::new(true);
        off.reset(&rams[0]);
        on.reset(&rams[0]);
        assert_eq!(off.slots(), &on.slots()[..40]);
        for ram in &rams[1..] {
            off.detect(ram);
            on.detect(ram);
            assert_eq!(off.slots(), &on.slots()[..40]);
            assert_eq!(on.slots().len(), 43);
        }
    }

    #[test]
    fn bcd_helper() {
        assert_eq!(d(0x00), 0);
        assert_eq!(d(0x42), 42);
        assert_eq!(d(0x99), 99);
        assert_eq!(d(0xA0), 90);
        assert_eq!(d(0x0F), 9);
        assert_eq!(d(0xFF), 99);
    }
}
