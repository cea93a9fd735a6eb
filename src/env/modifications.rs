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

    /// Whether the writes depend on the RAM of the frame (so it must be read before each frame).
    pub fn needs_ram(&self) -> bool {
        matches!(self, Modification::UnlimitedOxygen | Modification::DisableEnemies { missiles: true })
    }

    /// The RAM writes before a frame, given the RAM now. `start` is true before the first frame
    /// of an episode; `coin` is a fair random bit for the randomised start.
    pub fn writes(&self, ram: &[u8; 128], start: bool, coin: bool, out: &mut Vec<(usize, u8)>) {
        const FLOOR1: [(usize, u8); 3] = [(17, 65), (16, 12), (33, 255)];
        const FLOOR2: [(usize, u8); 3] = [(17, 100), (16, 6), (33, 255)];
        match *self {
            Modification::DisableMonkeys => out.extend((8..=11).map(|i| (i, 127))),
            Modification::DisableCoconut => out.extend([(33, 255), (35, 255)]),
            Modification::DisableThrownCoconut { all: true } => {
                out.extend((25..=30).map(|i| (i, 255)));
                out.extend([(31, 0), (32, 0)]);
            }
            Modification::DisableThrownCoconut { all: false } => out.extend([(25, 255), (28, 255), (31, 0)]),
            Modification::UnlimitedTime => out.push((59, 32)),
            Modification::ChangeLevel(l) => out.push((36, l)),
            Modification::SetKangarooPositionFloor1 if start => out.extend(FLOOR1),
            Modification::SetKangarooPositionFloor2 if start => out.extend(FLOOR2),
            Modification::RandomizeKangarooPosition if start => out.extend(if coin { FLOOR2 } else { FLOOR1 }),
            Modification::SetKangarooPositionFloor1
            | Modification::SetKangarooPositionFloor2
            | Modification::RandomizeKangarooPosition => {}
            Modification::DisableEnemies { missiles } => {
                out.extend((36..=39).map(|i| (i, 0)));
                out.push((60, 0));
                if missiles {
                    // A submarine lane's shared byte is its torpedo (a shark lane's is its diver).
                    for k in 0..4 {
                        if matches!(ram[89 + k] % 8, 4..=6) {
                            out.push((71 + k, 0));
                        }
                    }
                }
            }
            Modification::UnlimitedOxygen => {
                if ram[97] > 13 {
                    out.push((102, 63));
                }
                if ram[97] == 13 && ram[70] == 76 && ram[26] == 80 {
                    out.push((59, 3));
                }
            }
        }
    }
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
        let mut ram = [0u8; 128];
        let mut w = Vec::new();
        Modification::DisableMonkeys.writes(&ram, false, false, &mut w);
        assert_eq!(w, vec![(8, 127), (9, 127), (10, 127), (11, 127)]);
        w.clear();
        Modification::RandomizeKangarooPosition.writes(&ram, false, true, &mut w);
        assert!(w.is_empty(), "the start position is set only at an episode start");
        Modification::RandomizeKangarooPosition.writes(&ram, true, true, &mut w);
        assert_eq!(w, vec![(17, 100), (16, 6), (33, 255)]);
        w.clear();
        ram[97] = 50;
        ram[89 + 2] = 5; // lane 2 is a submarine lane
        Modification::UnlimitedOxygen.writes(&ram, false, false, &mut w);
        assert_eq!(w, vec![(102, 63)]);
        w.clear();
        Modification::DisableEnemies { missiles: true }.writes(&ram, false, false, &mut w);
        assert_eq!(w, vec![(36, 0), (37, 0), (38, 0), (39, 0), (60, 0), (73, 0)]);
    }
}
