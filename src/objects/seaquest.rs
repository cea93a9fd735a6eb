//! OCAtari 2.2.1's "ram"-mode Seaquest object extraction (reference/atari-objects.md §4, using the
//! common object model, arithmetic rules and history of §2). The detector keeps the previous slot
//! list, because several slots (Player reappearance, stale Shark/Submarine and
//! Diver/EnemyMissile slots, CollectedDiver positions) depend on it (§4.4).

use super::{Detector, EAST, GameObject, SavedObject, WEST};

/// Slot index of the Player.
const PLAYER: usize = 0;
/// First Shark slot (12 slots, `1 + 3k + j`).
const SHARK0: usize = 1;
/// First Submarine slot (12 slots, `13 + 3k + j`).
const SUB0: usize = 13;
/// First Diver slot (4 slots, `25 + m`).
const DIVER0: usize = 25;
/// First EnemyMissile slot (4 slots, `29 + m`).
const MISSILE0: usize = 29;
/// SurfaceSubmarine slot.
const SURFACE_SUB: usize = 33;
/// PlayerMissile slot.
const PLAYER_MISSILE: usize = 34;
/// OxygenBar slot.
const OXYGEN: usize = 35;
/// First CollectedDiver slot (6 slots, `36 + q`).
const COLLECTED0: usize = 36;
/// PlayerScore slot (HUD).
const SCORE: usize = 42;
/// Lives slot (HUD).
const LIVES: usize = 43;
/// OxygenBarDepleted slot (HUD).
const OXYGEN_DEPLETED: usize = 44;

/// Number of non-HUD slots.
const BASE_SLOTS: usize = 42;
/// Number of HUD slots appended when `hud` is on.
const HUD_SLOTS: usize = 3;

/// The categories this detector reports (OCAtari's class names).
pub const CATEGORIES: &[&str] = &[
    "Player",
    "Shark",
    "Submarine",
    "Diver",
    "EnemyMissile",
    "SurfaceSubmarine",
    "PlayerMissile",
    "OxygenBar",
    "CollectedDiver",
    "PlayerScore",
    "Lives",
    "OxygenBarDepleted",
];

/// The saved state of a Seaquest detector.
#[derive(serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct Saved {
    hud: bool,
    slots: Vec<Option<SavedObject>>,
}

/// Slot count: 42 without HUD, 45 with.
pub fn slot_count(hud: bool) -> usize {
    if hud {
        BASE_SLOTS + HUD_SLOTS
    } else {
        BASE_SLOTS
    }
}

/// BCD digit pair d(b) = 10·min(b div 16, 9) + min(b mod 16, 9) (§2.3).
fn bcd(b: u8) -> i32 {
    let b = i32::from(b);
    10 * (b / 16).min(9) + (b % 16).min(9)
}

/// An object without orientation or value.
fn plain(category: &'static str, x: i32, y: i32, w: i32, h: i32) -> GameObject {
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

/// An object carrying a value.
fn valued(category: &'static str, x: i32, y: i32, w: i32, h: i32, value: i32) -> GameObject {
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

/// The default Player: (76, 46, 16, 11), facing E.
fn default_player() -> GameObject {
    GameObject {
        category: "Player",
        x: 76,
        y: 46,
        w: 16,
        h: 11,
        orientation: Some(EAST),
        value: None,
    }
}

/// Whether lane `k` (0 = bottom … 3 = top) is a submarine lane: (r[89 + k] mod 8) ∈ {4, 5, 6}.
fn is_submarine_lane(ram: &[u8; 128], k: usize) -> bool {
    matches!(ram[89 + k] % 8, 4..=6)
}

/// Base y of lane `k`: 141 − 24·k.
fn lane_y(k: usize) -> i32 {
    // k is at most 3, so the cast is exact.
    141 - 24 * k as i32
}

/// OCAtari's Seaquest detector.
///
/// Holds the fixed-length slot list (42 slots, or 45 with HUD) and updates it in place on every
/// detection, as OCAtari 2.2.1 does; `None` is OCAtari's NoObject.
#[derive(Debug, Clone)]
pub struct Seaquest {
    /// Whether the HUD slots (PlayerScore, Lives, OxygenBarDepleted) are appended.
    hud: bool,
    /// The current slots (also the history for the next detection).
    slots: Vec<Option<GameObject>>,
}

impl Seaquest {
    /// A detector holding the initial slot list (§4.1 "Initial list"); call
    /// [`Detector::reset`] to run the reset detection.
    pub fn new(hud: bool) -> Seaquest {
        Seaquest {
            hud,
            slots: Self::initial_slots(hud),
        }
    }

    /// The initial list (§4.1): default Player, NoObject in 1–34, a full OxygenBar, six
    /// CollectedDiver placeholders at (0, 0), and with HUD the three HUD objects at their defaults.
    fn initial_slots(hud: bool) -> Vec<Option<GameObject>> {
        let mut slots: Vec<Option<GameObject>> = vec![None; slot_count(hud)];
        slots[PLAYER] = Some(default_player());
        slots[OXYGEN] = Some(valued("OxygenBar", 49, 170, 63, 5, 64));
        for slot in &mut slots[COLLECTED0..COLLECTED0 + 6] {
            *slot = Some(plain("CollectedDiver", 0, 0, 8, 9));
        }
        if hud {
            // Defaults; every HUD slot is recomputed by the reset detection.
            slots[SCORE] = Some(valued("PlayerScore", 99, 9, 6, 8, 0));
            slots[LIVES] = Some(valued("Lives", 58, 22, 7, 8, 1));
            slots[OXYGEN_DEPLETED] = Some(valued("OxygenBarDepleted", 49, 170, 0, 5, 0));
        }
        slots
    }

    /// Player (slot 0), history-dependent (§4.2, §4.4 item 1).
    fn detect_player(&mut self, ram: &[u8; 128]) {
        let death = ram[105];
        let slot = &mut self.slots[PLAYER];
        if death > 0 && death < 15 {
            *slot = None;
        } else if slot.is_none() {
            *slot = Some(default_player());
        } else {
            *slot = Some(GameObject {
                category: "Player",
                x: i32::from(ram[70]),
                y: i32::from(ram[97]) + 33,
                w: 16,
                h: 11,
                orientation: Some(if ram[86] == 0 { EAST } else { WEST }),
                value: None,
            });
        }
    }

    /// Sharks and Submarines (slots 1–24), with the stale-slot rule (§4.4 item 2).
    fn detect_enemies(&mut self, ram: &[u8; 128]) {
        for k in 0..4 {
            let submarine_lane = is_submarine_lane(ram, k);
            let formation = ram[36 + k];
            for j in 0..3 {
                let shark_slot = SHARK0 + 3 * k + j;
                let sub_slot = SUB0 + 3 * k + j;
                let occupied = (formation >> (2 - j)) & 1 == 1;
                if !occupied {
                    self.slots[shark_slot] = None;
                    self.slots[sub_slot] = None;
                    continue;
                }
                // j is at most 2, so the cast is exact.
                let x = (i32::from(ram[30 + k]) + 16 * j as i32) % 256;
                if x > 165 {
                    self.slots[shark_slot] = None;
                    self.slots[sub_slot] = None;
                } else if submarine_lane {
                    self.slots[sub_slot] = Some(plain("Submarine", x, lane_y(k), 8, 11));
                } else {
                    let y = lane_y(k) + i32::from(ram[93]) - 4;
                    self.slots[shark_slot] = Some(plain("Shark", x, y, 8, 7));
                }
            }
        }
    }

    /// Divers and enemy torpedoes (slots 25–32), with the stale-slot rule (§4.4 item 3).
    fn detect_divers_missiles(&mut self, ram: &[u8; 128]) {
        for m in 0..4 {
            let k = 3 - m;
            let v = i32::from(ram[74 - m]);
            let in_range = v > 0 && v < 160;
            let diver_slot = DIVER0 + m;
            let missile_slot = MISSILE0 + m;
            if is_submarine_lane(ram, k) {
                if in_range {
                    self.slots[missile_slot] =
                        Some(plain("EnemyMissile", v + 3, lane_y(k) + 4, 6, 4));
                    self.slots[diver_slot] = None;
                } else {
                    self.slots[missile_slot] = None;
                }
            } else if in_range {
                self.slots[diver_slot] = Some(plain("Diver", v, lane_y(k), 8, 11));
                self.slots[missile_slot] = None;
            } else {
                self.slots[diver_slot] = None;
            }
        }
    }

    /// SurfaceSubmarine, PlayerMissile and OxygenBar (slots 33–35).
    fn detect_misc(&mut self, ram: &[u8; 128]) {
        let surface_x = i32::from(ram[118]);
        self.slots[SURFACE_SUB] = if ram[60] >= 2 && surface_x < 160 {
            Some(plain("SurfaceSubmarine", surface_x, 45, 8, 11))
        } else {
            None
        };

        let missile_x = i32::from(ram[103]);
        self.slots[PLAYER_MISSILE] = if missile_x > 0 && missile_x < 160 {
            Some(plain(
                "PlayerMissile",
                missile_x,
                i32::from(ram[97]) + 40,
                8,
                1,
            ))
        } else {
            None
        };

        let oxygen = i32::from(ram[102]);
        self.slots[OXYGEN] = if oxygen != 0 {
            Some(valued("OxygenBar", 49, 170, oxygen.min(63), 5, oxygen))
        } else {
            None
        };
    }

    /// CollectedDiver (slots 36–41): positions only set when created (§4.4 item 4).
    fn detect_collected(&mut self, ram: &[u8; 128]) {
        let collected = usize::from(ram[62]);
        for q in 0..6 {
            let slot = &mut self.slots[COLLECTED0 + q];
            if q < collected {
                if slot.is_none() {
                    // q is at most 5, so the cast is exact.
                    *slot = Some(plain("CollectedDiver", 58 + 8 * q as i32, 178, 8, 9));
                }
            } else {
                *slot = None;
            }
        }
    }

    /// HUD slots 42–44 (§4.3).
    fn detect_hud(&mut self, ram: &[u8; 128]) {
        let score = 10000 * bcd(ram[56]) + 100 * bcd(ram[57]) + bcd(ram[58]);
        let (x, w) = match score {
            0 => (99, 6),
            1..=99 => (91, 14),
            100..=999 => (83, 22),
            1000..=9999 => (75, 30),
            10000..=99999 => (67, 38),
            _ => (59, 46),
        };
        self.slots[SCORE] = Some(valued("PlayerScore", x, 9, w, 8, score));

        let lives = i32::from(ram[59]);
        self.slots[LIVES] = if lives > 0 {
            Some(valued("Lives", 58, 22, 7 + 8 * (lives - 1), 8, lives))
        } else {
            None
        };

        let oxygen = i32::from(ram[102]);
        self.slots[OXYGEN_DEPLETED] = if oxygen != 64 {
            Some(valued(
                "OxygenBarDepleted",
                49 + oxygen,
                170,
                63 - oxygen,
                5,
                63 - oxygen,
            ))
        } else {
            None
        };
    }
}

impl Detector for Seaquest {
    fn reset(&mut self, ram: &[u8; 128]) {
        self.slots = Self::initial_slots(self.hud);
        self.detect(ram);
    }

    fn detect(&mut self, ram: &[u8; 128]) {
        self.detect_player(ram);
        self.detect_enemies(ram);
        self.detect_divers_missiles(ram);
        self.detect_misc(ram);
        self.detect_collected(ram);
        if self.hud {
            self.detect_hud(ram);
        }
    }

    fn slots(&self) -> &[Option<GameObject>] {
        &self.slots
    }

    fn save(&self) -> serde_json::Value {
        let saved = Saved { hud: self.hud, slots: super::save_slots(&self.slots) };
        serde_json::to_value(saved).unwrap_or(serde_json::Value::Null)
    }

    fn load(&mut self, state: &serde_json::Value) -> crate::Result<()> {
        let saved: Saved = super::decode_state("seaquest", state)?;
        if saved.hud != self.hud {
            return Err(crate::Error::Snapshot(format!("the seaquest detector state has hud {}, this env hud {}", saved.hud, self.hud)));
        }
        self.slots = super::load_slots(&saved.slots, CATEGORIES, slot_count(self.hud))?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn categories_list_every_reported_class() {
        for c in crate::objects::category_literals(include_str!("seaquest.rs")) {
            assert!(CATEGORIES.contains(&c.as_str()), "{c} is missing from CATEGORIES");
        }
    }

    #[test]
    fn saved_state_round_trips() {
        let d = det(true, &base_ram());
        let mut fresh = Seaquest::new(true);
        fresh.load(&d.save()).unwrap();
        assert_eq!(fresh.slots(), d.slots());
        assert!(Seaquest::new(false).load(&d.save()).is_err(), "another HUD setting");
    }

    /// A RAM with the player alive at the surface, full oxygen, nothing else present.
    fn base_ram() -> [u8; 128] {
        let mut r = [0u8; 128];
        r[70] = 76;
        r[97] = 13;
        r[102] = 64;
        r[59] = 3;
        r
    }

    fn det(hud: bool, ram: &[u8; 128]) -> Seaquest {
        let mut d = Seaquest::new(hud);
        d.reset(ram);
        d
    }

    fn cat(d: &Seaquest, i: usize) -> Option<&'static str> {
        d.slots()[i].as_ref().map(|o| o.category)
    }

    fn xywh(d: &Seaquest, i: usize) -> Option<(i32, i32, i32, i32)> {
        d.slots()[i].as_ref().map(|o| (o.x, o.y, o.w, o.h))
    }

    #[test]
    fn slot_counts() {
        assert_eq!(slot_count(false), 42);
        assert_eq!(slot_count(true), 45);
        assert_eq!(Seaquest::new(false).slots().len(), 42);
        assert_eq!(Seaquest::new(true).slots().len(), 45);
    }

    #[test]
    fn initial_list() {
        let d = Seaquest::new(false);
        assert_eq!(d.slots()[0], Some(default_player()));
        assert!(d.slots()[1..35].iter().all(Option::is_none));
        assert_eq!(xywh(&d, 35), Some((49, 170, 63, 5)));
        for q in 0..6 {
            assert_eq!(xywh(&d, 36 + q), Some((0, 0, 8, 9)));
            assert_eq!(cat(&d, 36 + q), Some("CollectedDiver"));
        }
    }

    #[test]
    fn bcd_helper() {
        assert_eq!(bcd(0x00), 0);
        assert_eq!(bcd(0x42), 42);
        assert_eq!(bcd(0x99), 99);
        assert_eq!(bcd(0xAF), 99);
        assert_eq!(bcd(0x1C), 19);
    }

    #[test]
    fn player_from_ram_on_reset_and_facing() {
        // The initial list holds a Player, so the reset detection reads the RAM.
        let mut r = base_ram();
        r[70] = 100;
        r[97] = 50;
        r[86] = 0;
        let mut d = det(false, &r);
        let p = d.slots()[0].clone().expect("player");
        assert_eq!((p.x, p.y, p.w, p.h), (100, 83, 16, 11));
        assert_eq!(p.orientation, Some(EAST));
        assert_eq!(p.value, None);
        assert_eq!(p.category, "Player");
        r[86] = 8;
        d.detect(&r);
        assert_eq!(
            d.slots()[0].as_ref().and_then(|o| o.orientation),
            Some(WEST)
        );
        r[86] = 1;
        d.detect(&r);
        assert_eq!(
            d.slots()[0].as_ref().and_then(|o| o.orientation),
            Some(WEST)
        );
    }

    #[test]
    fn player_death_and_reappearance() {
        let mut r = base_ram();
        r[70] = 30;
        r[97] = 60;
        r[86] = 8;
        let mut d = det(false, &r);
        assert_eq!(xywh(&d, 0), Some((30, 93, 16, 11)));
        // r[105] = 15 or more: still visible.
        r[105] = 23;
        d.detect(&r);
        assert_eq!(xywh(&d, 0), Some((30, 93, 16, 11)));
        r[105] = 15;
        d.detect(&r);
        assert!(d.slots()[0].is_some());
        for c in (1..15).rev() {
            r[105] = c;
            d.detect(&r);
            assert!(d.slots()[0].is_none(), "hidden at r[105] = {c}");
        }
        // Game-over style: r[105] = 0 and r[97] = 0 -> (76, 46) facing E, not the RAM.
        r[105] = 0;
        r[97] = 0;
        r[70] = 10;
        d.detect(&r);
        assert_eq!(d.slots()[0], Some(default_player()));
        // Next detection reads the RAM again.
        d.detect(&r);
        let p = d.slots()[0].clone().expect("player");
        assert_eq!((p.x, p.y), (10, 33));
        assert_eq!(p.orientation, Some(WEST));
    }

    #[test]
    fn player_hidden_at_reset_then_default() {
        let mut r = base_ram();
        r[105] = 5;
        r[70] = 20;
        r[97] = 70;
        let mut d = det(false, &r);
        assert!(d.slots()[0].is_none());
        r[105] = 0;
        d.detect(&r);
        assert_eq!(d.slots()[0], Some(default_player()));
        // A reset re-creates the default Player, so the RAM is used again.
        d.reset(&r);
        assert_eq!(xywh(&d, 0), Some((20, 103, 16, 11)));
    }

    #[test]
    fn sharks_per_lane_and_position() {
        let mut r = base_ram();
        r[93] = 6; // wobble +2
        for k in 0..4 {
            r[30 + k] = 20 + 10 * k as u8;
            r[89 + k] = 0; // shark lanes
        }
        r[36] = 0b100; // lane 0: left only
        r[37] = 0b010; // lane 1: middle only
        r[38] = 0b001; // lane 2: right only
        r[39] = 0b111; // lane 3: all
        let d = det(false, &r);
        let expect = |k: usize, j: usize| {
            let x = 20 + 10 * k as i32 + 16 * j as i32;
            Some((x, 141 - 24 * k as i32 + 2, 8, 7))
        };
        assert_eq!(xywh(&d, 1), expect(0, 0));
        assert!(d.slots()[2].is_none() && d.slots()[3].is_none());
        assert!(d.slots()[4].is_none() && d.slots()[6].is_none());
        assert_eq!(xywh(&d, 5), expect(1, 1));
        assert!(d.slots()[7].is_none() && d.slots()[8].is_none());
        assert_eq!(xywh(&d, 9), expect(2, 2));
        for j in 0..3 {
            assert_eq!(xywh(&d, 10 + j), expect(3, j));
            assert_eq!(cat(&d, 10 + j), Some("Shark"));
        }
        assert!(d.slots()[13..25].iter().all(Option::is_none));
        let s = d.slots()[1].clone().expect("shark");
        assert_eq!((s.orientation, s.value), (None, None));
    }

    #[test]
    fn shark_wobble_negative_offset() {
        let mut r = base_ram();
        r[30 + 3] = 5;
        r[36 + 3] = 0b100;
        r[93] = 0;
        let d = det(false, &r);
        assert_eq!(xywh(&d, 10), Some((5, 69 - 4, 8, 7)));
    }

    #[test]
    fn submarines_by_lane_type() {
        for t in 0u8..=255 {
            let mut r = base_ram();
            r[31] = 40;
            r[37] = 0b100;
            r[90] = t;
            let d = det(false, &r);
            if matches!(t % 8, 4..=6) {
                assert_eq!(xywh(&d, 13 + 3), Some((40, 117, 8, 11)), "type {t}");
                assert_eq!(cat(&d, 16), Some("Submarine"));
                assert!(d.slots()[4].is_none());
            } else {
                assert_eq!(cat(&d, 4), Some("Shark"), "type {t}");
                assert!(d.slots()[16].is_none());
            }
        }
    }

    #[test]
    fn enemy_x_mod_256_and_offscreen() {
        let mut r = base_ram();
        // Lane 0, x = 250: j=0 -> 250 (off), j=1 -> 266 mod 256 = 10, j=2 -> 26.
        r[30] = 250;
        r[36] = 0b111;
        r[89] = 4;
        let d = det(false, &r);
        assert!(d.slots()[13].is_none());
        assert_eq!(xywh(&d, 14), Some((10, 141, 8, 11)));
        assert_eq!(xywh(&d, 15), Some((26, 141, 8, 11)));
        // x = 165 is on screen, 166 is not.
        let mut r = base_ram();
        r[30] = 165;
        r[36] = 0b100;
        let mut d = det(false, &r);
        assert_eq!(xywh(&d, 1), Some((165, 141 - 4, 8, 7)));
        r[30] = 166;
        d.detect(&r);
        assert!(d.slots()[1].is_none());
    }

    #[test]
    fn offscreen_and_unoccupied_clear_both_slots() {
        let mut r = base_ram();
        r[30] = 50;
        r[36] = 0b100;
        r[89] = 0;
        let mut d = det(false, &r);
        // Make both slots hold something: shark, then flip to submarine.
        r[89] = 5;
        d.detect(&r);
        assert_eq!(cat(&d, 1), Some("Shark"));
        assert_eq!(cat(&d, 13), Some("Submarine"));
        r[30] = 200;
        d.detect(&r);
        assert!(d.slots()[1].is_none() && d.slots()[13].is_none());
        r[30] = 50;
        d.detect(&r);
        r[89] = 0;
        d.detect(&r);
        assert!(d.slots()[1].is_some() && d.slots()[13].is_some());
        r[36] = 0;
        d.detect(&r);
        assert!(d.slots()[1].is_none() && d.slots()[13].is_none());
    }

    #[test]
    fn stale_shark_submarine_left_untouched() {
        let mut r = base_ram();
        r[32] = 60;
        r[38] = 0b010;
        r[91] = 0; // lane 2 shark
        r[93] = 4;
        let mut d = det(false, &r);
        let shark = d.slots()[1 + 6 + 1].clone();
        assert_eq!(xywh(&d, 8), Some((76, 93, 8, 7)));
        // Flip to submarine and move: the stale shark stays where it was.
        r[91] = 6;
        r[32] = 70;
        r[93] = 7;
        d.detect(&r);
        assert_eq!(d.slots()[8], shark);
        assert_eq!(xywh(&d, 20), Some((86, 93, 8, 11)));
        // Flip back: shark updated, stale submarine kept.
        let sub = d.slots()[20].clone();
        r[91] = 8;
        r[32] = 80;
        d.detect(&r);
        assert_eq!(xywh(&d, 8), Some((96, 96, 8, 7)));
        assert_eq!(d.slots()[20], sub);
    }

    #[test]
    fn divers_lane_mapping() {
        let mut r = base_ram();
        // m = 0..3 uses r[74 - m] and lane k = 3 - m.
        r[74] = 10;
        r[73] = 20;
        r[72] = 30;
        r[71] = 40;
        let d = det(false, &r);
        for m in 0..4 {
            let k = 3 - m as i32;
            let v = 10 + 10 * m as i32;
            assert_eq!(xywh(&d, 25 + m), Some((v, 141 - 24 * k, 8, 11)));
            assert_eq!(cat(&d, 25 + m), Some("Diver"));
            assert!(d.slots()[29 + m].is_none());
        }
    }

    #[test]
    fn enemy_missiles_lane_mapping() {
        let mut r = base_ram();
        for k in 0..4 {
            r[89 + k] = 4 + (k as u8 % 3) + 16;
        }
        r[74] = 1;
        r[73] = 159;
        r[72] = 100;
        r[71] = 3;
        let d = det(false, &r);
        let vs = [1, 159, 100, 3];
        for (m, v) in vs.into_iter().enumerate() {
            let k = 3 - m as i32;
            assert_eq!(xywh(&d, 29 + m), Some((v + 3, 145 - 24 * k, 6, 4)));
            assert_eq!(cat(&d, 29 + m), Some("EnemyMissile"));
            assert!(d.slots()[25 + m].is_none());
        }
    }

    #[test]
    fn diver_missile_range_and_stale() {
        let mut r = base_ram();
        // Top lane (k = 3, m = 0, byte r[74]) as submarine lane with a torpedo.
        r[92] = 4;
        r[74] = 50;
        let mut d = det(false, &r);
        assert_eq!(xywh(&d, 29), Some((53, 73, 6, 4)));
        // Lane turns into a shark lane, byte out of range: torpedo stays (stale), diver cleared.
        r[92] = 0;
        r[74] = 0;
        d.detect(&r);
        assert_eq!(xywh(&d, 29), Some((53, 73, 6, 4)));
        assert!(d.slots()[25].is_none());
        r[74] = 160;
        d.detect(&r);
        assert_eq!(xywh(&d, 29), Some((53, 73, 6, 4)));
        // In range in a shark lane: diver appears and clears the torpedo.
        r[74] = 159;
        d.detect(&r);
        assert_eq!(xywh(&d, 25), Some((159, 69, 8, 11)));
        assert!(d.slots()[29].is_none());
        // Lane flips to submarine, out of range: missile cleared, diver stale.
        r[92] = 5;
        r[74] = 200;
        d.detect(&r);
        assert_eq!(xywh(&d, 25), Some((159, 69, 8, 11)));
        assert!(d.slots()[29].is_none());
        // In range in submarine lane: missile appears and clears the diver.
        r[74] = 20;
        d.detect(&r);
        assert!(d.slots()[25].is_none());
        assert_eq!(xywh(&d, 29), Some((23, 73, 6, 4)));
        // Same lane, out of range: missile cleared.
        r[74] = 0;
        d.detect(&r);
        assert!(d.slots()[29].is_none() && d.slots()[25].is_none());
    }

    #[test]
    fn surface_submarine() {
        let mut r = base_ram();
        r[60] = 2;
        r[118] = 159;
        let mut d = det(false, &r);
        assert_eq!(xywh(&d, 33), Some((159, 45, 8, 11)));
        assert_eq!(cat(&d, 33), Some("SurfaceSubmarine"));
        r[118] = 0;
        d.detect(&r);
        assert_eq!(xywh(&d, 33), Some((0, 45, 8, 11)));
        r[118] = 160;
        d.detect(&r);
        assert!(d.slots()[33].is_none());
        r[118] = 10;
        r[60] = 1;
        d.detect(&r);
        assert!(d.slots()[33].is_none());
    }

    #[test]
    fn player_missile() {
        let mut r = base_ram();
        r[103] = 80;
        r[97] = 50;
        let mut d = det(false, &r);
        assert_eq!(xywh(&d, 34), Some((80, 90, 8, 1)));
        assert_eq!(cat(&d, 34), Some("PlayerMissile"));
        r[103] = 0;
        d.detect(&r);
        assert!(d.slots()[34].is_none());
        r[103] = 160;
        d.detect(&r);
        assert!(d.slots()[34].is_none());
        r[103] = 159;
        d.detect(&r);
        assert!(d.slots()[34].is_some());
    }

    #[test]
    fn oxygen_bar() {
        let mut r = base_ram();
        let mut d = det(false, &r);
        let o = d.slots()[35].clone().expect("oxygen");
        assert_eq!((o.x, o.y, o.w, o.h, o.value), (49, 170, 63, 5, Some(64)));
        assert_eq!(o.category, "OxygenBar");
        r[102] = 63;
        d.detect(&r);
        assert_eq!(
            d.slots()[35].as_ref().map(|o| (o.w, o.value)),
            Some((63, Some(63)))
        );
        r[102] = 10;
        d.detect(&r);
        assert_eq!(
            d.slots()[35].as_ref().map(|o| (o.w, o.value)),
            Some((10, Some(10)))
        );
        r[102] = 0;
        d.detect(&r);
        assert!(d.slots()[35].is_none());
        r[102] = 1;
        d.detect(&r);
        assert_eq!(xywh(&d, 35), Some((49, 170, 1, 5)));
    }

    #[test]
    fn collected_divers() {
        let mut r = base_ram();
        let mut d = det(false, &r);
        assert!(d.slots()[36..42].iter().all(Option::is_none));
        r[62] = 2;
        d.detect(&r);
        assert_eq!(xywh(&d, 36), Some((58, 178, 8, 9)));
        assert_eq!(xywh(&d, 37), Some((66, 178, 8, 9)));
        assert!(d.slots()[38..42].iter().all(Option::is_none));
        r[62] = 6;
        d.detect(&r);
        for q in 0..6 {
            assert_eq!(xywh(&d, 36 + q), Some((58 + 8 * q as i32, 178, 8, 9)));
            assert_eq!(cat(&d, 36 + q), Some("CollectedDiver"));
        }
        r[62] = 1;
        d.detect(&r);
        assert!(d.slots()[37..42].iter().all(Option::is_none));
        assert!(d.slots()[36].is_some());
    }

    #[test]
    fn collected_divers_placeholders_survive_reset() {
        let mut r = base_ram();
        r[62] = 3;
        let mut d = det(false, &r);
        for q in 0..3 {
            assert_eq!(xywh(&d, 36 + q), Some((0, 0, 8, 9)));
        }
        assert!(d.slots()[39..42].iter().all(Option::is_none));
        r[62] = 4;
        d.detect(&r);
        assert_eq!(xywh(&d, 36), Some((0, 0, 8, 9)));
        assert_eq!(xywh(&d, 39), Some((82, 178, 8, 9)));
        r[62] = 0;
        d.detect(&r);
        r[62] = 1;
        d.detect(&r);
        assert_eq!(xywh(&d, 36), Some((58, 178, 8, 9)));
    }

    #[test]
    fn hud_score_thresholds() {
        let cases: [([u8; 3], i32, i32, i32); 12] = [
            ([0x00, 0x00, 0x00], 0, 99, 6),
            ([0x00, 0x00, 0x01], 1, 91, 14),
            ([0x00, 0x00, 0x99], 99, 91, 14),
            ([0x00, 0x01, 0x00], 100, 83, 22),
            ([0x00, 0x09, 0x99], 999, 83, 22),
            ([0x00, 0x10, 0x00], 1000, 75, 30),
            ([0x00, 0x99, 0x99], 9999, 75, 30),
            ([0x01, 0x00, 0x00], 10000, 67, 38),
            ([0x09, 0x99, 0x99], 99999, 67, 38),
            ([0x10, 0x00, 0x00], 100000, 59, 46),
            ([0x99, 0x99, 0x99], 999999, 59, 46),
            ([0xFF, 0x0A, 0x20], 990920, 59, 46),
        ];
        for (bytes, s, x, w) in cases {
            let mut r = base_ram();
            r[56..59].copy_from_slice(&bytes);
            let d = det(true, &r);
            let o = d.slots()[42].clone().expect("score");
            assert_eq!(o.category, "PlayerScore");
            assert_eq!(
                (o.x, o.y, o.w, o.h, o.value),
                (x, 9, w, 8, Some(s)),
                "{bytes:?}"
            );
        }
    }

    #[test]
    fn hud_lives() {
        let mut r = base_ram();
        r[59] = 3;
        let mut d = det(true, &r);
        let o = d.slots()[43].clone().expect("lives");
        assert_eq!(o.category, "Lives");
        assert_eq!((o.x, o.y, o.w, o.h, o.value), (58, 22, 23, 8, Some(3)));
        r[59] = 1;
        d.detect(&r);
        assert_eq!(
            d.slots()[43].as_ref().map(|o| (o.w, o.value)),
            Some((7, Some(1)))
        );
        r[59] = 0;
        d.detect(&r);
        assert!(d.slots()[43].is_none());
    }

    #[test]
    fn hud_oxygen_depleted() {
        let mut r = base_ram();
        let mut d = det(true, &r);
        assert!(d.slots()[44].is_none());
        r[102] = 0;
        d.detect(&r);
        let o = d.slots()[44].clone().expect("depleted");
        assert_eq!(o.category, "OxygenBarDepleted");
        assert_eq!((o.x, o.y, o.w, o.h, o.value), (49, 170, 63, 5, Some(63)));
        r[102] = 20;
        d.detect(&r);
        assert_eq!(
            d.slots()[44].as_ref().map(|o| (o.x, o.w, o.value)),
            Some((69, 43, Some(43)))
        );
        r[102] = 63;
        d.detect(&r);
        assert_eq!(
            d.slots()[44].as_ref().map(|o| (o.x, o.w, o.value)),
            Some((112, 0, Some(0)))
        );
        // No wrap: values above 64 give negative width/value.
        r[102] = 70;
        d.detect(&r);
        assert_eq!(
            d.slots()[44].as_ref().map(|o| (o.x, o.w, o.value)),
            Some((119, -7, Some(-7)))
        );
    }

    #[test]
    fn orientation_and_value_only_where_expected() {
        let mut r = base_ram();
        r[36] = 0b111;
        r[37] = 0b111;
        r[89] = 4;
        r[30] = 10;
        r[31] = 10;
        r[71] = 30;
        r[72] = 30;
        r[60] = 3;
        r[118] = 20;
        r[103] = 30;
        r[62] = 6;
        r[102] = 30;
        let mut d = det(true, &r);
        d.detect(&r);
        for (i, o) in d.slots().iter().enumerate() {
            let Some(o) = o else { continue };
            assert_eq!(o.orientation.is_some(), o.category == "Player", "slot {i}");
            let valued = matches!(
                o.category,
                "OxygenBar" | "PlayerScore" | "Lives" | "OxygenBarDepleted"
            );
            assert_eq!(o.value.is_some(), valued, "slot {i}");
        }
    }

    /// A tiny deterministic generator for the prefix test.
    fn lcg(state: &mut u64) -> u8 {
        *state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*state >> 33) as u8
    }

    #[test]
    fn hud_off_is_prefix_of_hud_on() {
        let mut seed = 12345u64;
        let mut off = Seaquest::new(false);
        let mut on = Seaquest::new(true);
        for step in 0..2000 {
            let mut r = [0u8; 128];
            for b in r.iter_mut() {
                *b = lcg(&mut seed);
            }
            // Keep some bytes in realistic ranges so all branches get exercised.
            r[105] = lcg(&mut seed) % 24;
            r[62] = lcg(&mut seed) % 7;
            r[102] = lcg(&mut seed) % 65;
            r[59] = lcg(&mut seed) % 5;
            if step % 500 == 0 {
                off.reset(&r);
                on.reset(&r);
            } else {
                off.detect(&r);
                on.detect(&r);
            }
            assert_eq!(off.slots(), &on.slots()[..42], "step {step}");
            assert_eq!(on.slots().len(), 45);
            assert!(on.slots()[42].is_some());
        }
    }
}
