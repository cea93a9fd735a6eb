//! Game modifications (HackAtari 0.0.6, reference/atari-objects.md §5): RAM writes applied
//! before every emulated frame, selected by HackAtari's names. Unlike HackAtari, an unknown
//! name is an error listing the known ones, `disable_thrown_coconut` clears all three coconut
//! slots, `disable_enemies` also removes enemy torpedoes, and the start-position modifications
//! act at the start of every episode (as the thesis says), not once per environment object.

use crate::error::{Error, Result};
use crate::objects::Game;

/// One modification.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Modification {
    /// Kangaroo: all four monkey rows marked absent.
    DisableMonkeys,
    /// Kangaroo: no falling coconut.
    DisableCoconut,
    /// Kangaroo: no thrown coconuts; with `all`, in all three slots (HackAtari 0.0.6 clears only
    /// the first).
    DisableThrownCoconut {
        /// Clear all three slots.
        all: bool,
    },
    /// Kangaroo: the timer held at 2000.
    UnlimitedTime,
    /// Kangaroo: the level layout locked to 0, 1 or 2.
    ChangeLevel(u8),
    /// Kangaroo: start on floor 1 (the middle start).
    SetKangarooPositionFloor1,
    /// Kangaroo: start on floor 2 (the upper start).
    SetKangarooPositionFloor2,
    /// Kangaroo: start on floor 1 or 2 at random.
    RandomizeKangarooPosition,
    /// Seaquest: no enemies in any lane and no surface patrol; with `missiles`, no enemy
    /// torpedoes either (HackAtari leaves them, §5.3).
    DisableEnemies {
        /// Also clear torpedoes in submarine lanes.
        missiles: bool,
    },
    /// Seaquest: oxygen held full under water, lives restored at the game start position.
    UnlimitedOxygen,
}

/// HackAtari's names, per game.
pub const KANGAROO_NAMES: &[&str] = &[
    "disable_monkeys",
    "disable_coconut",
    "disable_thrown_coconut",
    "unlimited_time",
    "change_level_0",
    "change_level_1",
    "change_level_2",
    "set_kangaroo_position_floor1",
    "set_kangaroo_position_floor2",
    "randomize_kangaroo_position",
];
/// HackAtari's names for Seaquest.
pub const SEAQUEST_NAMES: &[&str] = &["disable_enemies", "unlimited_oxygen"];

impl Modification {
    /// The modification named `name` (HackAtari's spelling) for `game`.
    pub fn from_name(game: Game, name: &str) -> Result<Modification> {
        let m = match (game, name) {
            (Game::Kangaroo, "disable_monkeys") => Modification::DisableMonkeys,
            (Game::Kangaroo, "disable_coconut") => Modification::DisableCoconut,
            (Game::Kangaroo, "disable_thrown_coconut") => Modification::DisableThrownCoconut { all: true },
            (Game::Kangaroo, "unlimited_time") => Modification::UnlimitedTime,
            (Game::Kangaroo, "change_level_0") => Modification::ChangeLevel(0),
            (Game::Kangaroo, "change_level_1") => Modification::ChangeLevel(1),
            (Game::Kangaroo, "change_level_2") => Modification::ChangeLevel(2),
            (Game::Kangaroo, "set_kangaroo_position_floor1") => Modification::SetKangarooPositionFloor1,
            (Game::Kangaroo, "set_kangaroo_position_floor2") => Modification::SetKangarooPositionFloor2,
            (Game::Kangaroo, "randomize_kangaroo_position") => Modification::RandomizeKangarooPosition,
            (Game::Seaquest, "disable_enemies") => Modification::DisableEnemies { missiles: true },
            (Game::Seaquest, "unlimited_oxygen") => Modification::UnlimitedOxygen,
            _ => {
                let known = match game {
                    Game::Kangaroo => KANGAROO_NAMES,
                    Game::Seaquest => SEAQUEST_NAMES,
                };
                return Err(Error::Invalid(format!(
                    "unknown {} modification '{name}'; known: {}",
                    game.rom(),
                    known.join(", ")
                )));
            }
        };
        Ok(m)
    }

    /// Whether this modification acts once, at the start of an episode.
    pub fn is_episode_start(&self) -> bool {
        matches!(
            self,
            Modification::SetKangarooPositionFloor1 | Modification::SetKangarooPositionFloor2 | Modification::RandomizeKangarooPosition
        )
    }

    /// The RAM writes before a frame. `start` is true before the first frame of an episode;
    /// `coin` is a fair random bit for the randomised start. Writes that depend on the RAM carry
    /// their conditions, which the emulator evaluates on the RAM before that frame.
    pub fn writes(&self, start: bool, coin: bool, out: &mut Vec<Write>) {
        const FLOOR1: [(usize, u8); 3] = [(17, 65), (16, 12), (33, 255)];
        const FLOOR2: [(usize, u8); 3] = [(17, 100), (16, 6), (33, 255)];
        let mut put = |idx: usize, val: u8| out.push(Write { idx, val, when: Vec::new() });
        match *self {
            Modification::DisableMonkeys => (8..=11).for_each(|i| put(i, 127)),
            Modification::DisableCoconut => [(33, 255), (35, 255)].into_iter().for_each(|(i, v)| put(i, v)),
            Modification::DisableThrownCoconut { all: true } => {
                (25..=30).for_each(|i| put(i, 255));
                put(31, 0);
                put(32, 0);
            }
            Modification::DisableThrownCoconut { all: false } => [(25, 255), (28, 255), (31, 0)].into_iter().for_each(|(i, v)| put(i, v)),
            Modification::UnlimitedTime => put(59, 32),
            Modification::ChangeLevel(l) => put(36, l),
            Modification::SetKangarooPositionFloor1 if start => FLOOR1.into_iter().for_each(|(i, v)| put(i, v)),
            Modification::SetKangarooPositionFloor2 if start => FLOOR2.into_iter().for_each(|(i, v)| put(i, v)),
            Modification::RandomizeKangarooPosition if start => (if coin { FLOOR2 } else { FLOOR1 }).into_iter().for_each(|(i, v)| put(i, v)),
            Modification::SetKangarooPositionFloor1
            | Modification::SetKangarooPositionFloor2
            | Modification::RandomizeKangarooPosition => {}
            Modification::DisableEnemies { missiles } => {
                (36..=39).for_each(|i| put(i, 0));
                put(60, 0);
                if missiles {
                    // A submarine lane's shared byte is its torpedo (a shark lane's is its diver).
                    for k in 0..4 {
                        out.push(Write { idx: 71 + k, val: 0, when: vec![Cond::Mod8In(89 + k, 4, 6)] });
                    }
                }
            }
            Modification::UnlimitedOxygen => {
                out.push(Write { idx: 102, val: 63, when: vec![Cond::Gt(97, 13)] });
                out.push(Write { idx: 59, val: 3, when: vec![Cond::Eq(97, 13), Cond::Eq(70, 76), Cond::Eq(26, 80)] });
            }
        }
    }
}

/// A condition on one RAM byte, evaluated before a frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cond {
    /// ram[i] == v.
    Eq(usize, u8),
    /// ram[i] > v.
    Gt(usize, u8),
    /// lo <= ram[i] mod 8 <= hi.
    Mod8In(usize, u8, u8),
}

impl Cond {
    /// Whether the condition holds on `ram`.
    pub fn holds(&self, ram: &[u8; 128]) -> bool {
        match *self {
            Cond::Eq(i, v) => ram[i] == v,
            Cond::Gt(i, v) => ram[i] > v,
            Cond::Mod8In(i, lo, hi) => (lo..=hi).contains(&(ram[i] % 8)),
        }
    }

    /// The (index, op, a, b) form the emulator glue reads: op 0 is ==, 1 is >, 2 is mod 8 in [a, b].
    pub fn encode(&self) -> (usize, u8, u8, u8) {
        match *self {
            Cond::Eq(i, v) => (i, 0, v, 0),
            Cond::Gt(i, v) => (i, 1, v, 0),
            Cond::Mod8In(i, lo, hi) => (i, 2, lo, hi),
        }
    }
}

/// One RAM write, made only when all its conditions hold.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Write {
    /// RAM index.
    pub idx: usize,
    /// Value.
    pub val: u8,
    /// Conditions on the RAM before the frame (all must hold).
    pub when: Vec<Cond>,
}

/// Parses a list of names for a game, rejecting unknown and duplicate ones.
pub fn parse(game: Game, names: &[String]) -> Result<Vec<Modification>> {
    let mut out: Vec<Modification> = Vec::with_capacity(names.len());
    for name in names {
        let m = Modification::from_name(game, name)?;
        if !out.contains(&m) {
            out.push(m);
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_names_list_the_known_ones() {
        let err = Modification::from_name(Game::Kangaroo, "disable_monkey").unwrap_err().to_string();
        assert!(err.contains("unknown kangaroo modification 'disable_monkey'") && err.contains("disable_monkeys"), "{err}");
        let err = Modification::from_name(Game::Seaquest, "disable_monkeys").unwrap_err().to_string();
        assert!(err.contains("known: disable_enemies, unlimited_oxygen"), "{err}");
    }

    #[test]
    fn writes_follow_hackatari() {
        let plain = |m: Modification, start: bool, coin: bool| {
            let mut w = Vec::new();
            m.writes(start, coin, &mut w);
            w.into_iter().map(|w| (w.idx, w.val, w.when.len())).collect::<Vec<_>>()
        };
        assert_eq!(plain(Modification::DisableMonkeys, false, false), vec![(8, 127, 0), (9, 127, 0), (10, 127, 0), (11, 127, 0)]);
        assert!(plain(Modification::RandomizeKangarooPosition, false, true).is_empty(), "the start position is set only at an episode start");
        assert_eq!(plain(Modification::RandomizeKangarooPosition, true, true), vec![(17, 100, 0), (16, 6, 0), (33, 255, 0)]);
        let mut ram = [0u8; 128];
        ram[97] = 50;
        ram[89 + 2] = 5; // lane 2 is a submarine lane
        let mut w = Vec::new();
        Modification::UnlimitedOxygen.writes(false, false, &mut w);
        Modification::DisableEnemies { missiles: true }.writes(false, false, &mut w);
        let active: Vec<(usize, u8)> = w.iter().filter(|w| w.when.iter().all(|c| c.holds(&ram))).map(|w| (w.idx, w.val)).collect();
        assert_eq!(active, vec![(102, 63), (36, 0), (37, 0), (38, 0), (39, 0), (60, 0), (73, 0)]);
    }
}
