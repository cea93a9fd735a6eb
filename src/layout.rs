//! The object layout of a game (Section 4.2.1, Table 5.2): which object categories the
//! object-centric state Z ∈ R^{E×D} holds, in which rows, and with which fourth feature.
//!
//! Every row range, every typed constant of the logic programs (`player`, `ladder1` … `ladder6`)
//! and every selection of objects by a valuation comes from this one table, never from
//! hand-kept index lists (BlendRL's stale `objs[:, 32:36]` slices, blendrl.md §9.3–9.4).

use serde::{Deserialize, Serialize};

use crate::logic::{ObjectType, TypeEnv};

/// Number of features per object row: `[visible, x, y, orientation or value]` (Section 5.1.1).
pub const FEATURES: usize = 4;
/// Column of the visibility flag.
pub const VISIBLE: usize = 0;
/// Column of the x coordinate of the object's centre, in screen points.
pub const X: usize = 1;
/// Column of the y coordinate of the object's centre, in screen points (y grows downwards).
pub const Y: usize = 2;
/// Column of the orientation (16-point compass, E = 4, W = 12) or the value of the object.
pub const EXTRA: usize = 3;

/// What the fourth feature of a category's rows holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Feature {
    /// The orientation of the object (OCAtari's enum value).
    Orientation,
    /// The value of a value-carrying object (e.g. Seaquest's oxygen bar).
    Value,
    /// Always 0.
    #[default]
    None,
}

/// One category of objects as declared in a game config.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CategorySpec {
    /// OCAtari's class name, e.g. `ThrownCoconut`.
    pub category: String,
    /// Maximum number of simultaneous objects (OCAtari's `MAX_NB_OBJECTS`).
    pub max: usize,
    /// What the fourth feature holds.
    #[serde(default)]
    pub feature: Feature,
    /// Bounding-box size `[w, h]` of the category's objects in scene points (OCAtari's `w`,
    /// `h`), used by primitive proxies (Section 4.2.3 (2)); optional, omitted when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub size: Option<[f64; 2]>,
}

/// A category with its place in the state tensor.
#[derive(Debug, Clone, PartialEq)]
pub struct Category {
    /// OCAtari's class name, e.g. `ThrownCoconut`.
    pub name: String,
    /// The logic type of its objects: the class name in snake case, e.g. `thrown_coconut`.
    pub type_name: String,
    /// First row of the category in the state tensor.
    pub offset: usize,
    /// Number of rows (maximum count).
    pub count: usize,
    /// What the fourth feature holds.
    pub feature: Feature,
    /// Bounding-box size `[w, h]` in scene points, if the config gives one.
    pub size: Option<[f64; 2]>,
}

impl Category {
    /// The rows of this category in the state tensor.
    pub fn rows(&self) -> std::ops::Range<usize> {
        self.offset..self.offset + self.count
    }

    /// The logic constants naming this category's objects, in row order: the type name for a
    /// single object (`player`), else the type name with a 1-based index (`ladder1`, …).
    pub fn constants(&self) -> Vec<String> {
        if self.count == 1 {
            vec![self.type_name.clone()]
        } else {
            (1..=self.count).map(|i| format!("{}{i}", self.type_name)).collect()
        }
    }
}

/// The object layout: categories in slot order, each with its row range.
#[derive(Debug, Clone, PartialEq)]
pub struct ObjectLayout {
    categories: Vec<Category>,
}

impl ObjectLayout {
    /// Builds the layout from the config's category list, checking names and counts.
    pub fn new(specs: &[CategorySpec]) -> Result<Self, String> {
        let mut categories = Vec::with_capacity(specs.len());
        let mut offset = 0;
        for (i, spec) in specs.iter().enumerate() {
            let name = spec.category.trim();
            if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric()) {
                return Err(format!(
                    "objects[{i}].category: '{}' is not a class name (letters and digits, e.g. ThrownCoconut)",
                    spec.category
                ));
            }
            if spec.max == 0 {
                return Err(format!("objects[{i}].max: must be at least 1 for '{name}'"));
            }
            if let Some([w, h]) = spec.size {
                if !(w.is_finite() && h.is_finite() && w > 0.0 && h > 0.0) {
                    return Err(format!(
                        "objects[{i}].size: [{w}, {h}] is not a size; write [w, h] with positive widths and heights in points"
                    ));
                }
            }
            let type_name = snake_case(name);
            if categories.iter().any(|c: &Category| c.type_name == type_name) {
                return Err(format!("objects[{i}].category: '{name}' is listed twice"));
            }
            categories.push(Category {
                name: name.to_string(),
                type_name,
                offset,
                count: spec.max,
                feature: spec.feature,
                size: spec.size,
            });
            offset += spec.max;
        }
        if categories.first().map(|c| c.type_name.as_str()) != Some("player") {
            return Err("objects[0].category: the first category must be Player (the object the agent controls)".into());
        }
        if categories[0].count != 1 {
            return Err("objects[0].max: there must be exactly one Player".into());
        }
        Ok(Self { categories })
    }

    /// Categories in slot order.
    pub fn categories(&self) -> &[Category] {
        &self.categories
    }

    /// E, the number of rows of the state tensor.
    pub fn num_rows(&self) -> usize {
        self.categories.last().map_or(0, |c| c.offset + c.count)
    }

    /// The category with the given logic type name (`ladder`) or class name (`Ladder`).
    pub fn category(&self, name: &str) -> Option<&Category> {
        self.categories.iter().find(|c| c.type_name == name || c.name == name)
    }

    /// The index of a category in the config's `objects:` list (for error messages such as
    /// `objects[3].size`), by logic type name or class name.
    pub fn category_index(&self, name: &str) -> Option<usize> {
        self.categories.iter().position(|c| c.type_name == name || c.name == name)
    }

    /// The row of the player (always 0).
    pub fn player_row(&self) -> usize {
        0
    }

    /// The row named by a logic constant (`player`, `ladder3`).
    pub fn constant_row(&self, constant: &str) -> Option<usize> {
        self.categories.iter().find_map(|c| {
            c.constants().iter().position(|k| k == constant).map(|i| c.offset + i)
        })
    }

    /// The logic types and constants this layout provides to rule files.
    pub fn type_env(&self) -> TypeEnv {
        TypeEnv {
            object_types: self
                .categories
                .iter()
                .map(|c| ObjectType { name: c.type_name.clone(), constants: c.constants() })
                .collect(),
        }
    }
}

/// `ThrownCoconut` → `thrown_coconut`.
pub fn snake_case(name: &str) -> String {
    let mut out = String::with_capacity(name.len() + 4);
    for (i, ch) in name.chars().enumerate() {
        if ch.is_ascii_uppercase() {
            if i > 0 {
                out.push('_');
            }
            out.push(ch.to_ascii_lowercase());
        } else {
            out.push(ch);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(category: &str, max: usize) -> CategorySpec {
        CategorySpec { category: category.into(), max, feature: Feature::None, size: None }
    }

    #[test]
    fn rows_and_constants_follow_the_category_table() {
        let layout =
            ObjectLayout::new(&[spec("Player", 1), spec("ThrownCoconut", 3), spec("Ladder", 6)])
                .unwrap();
        assert_eq!(layout.num_rows(), 10);
        let ladder = layout.category("ladder").unwrap();
        assert_eq!(ladder.rows(), 4..10);
        assert_eq!(layout.constant_row("ladder1"), Some(4));
        assert_eq!(layout.constant_row("thrown_coconut3"), Some(3));
        assert_eq!(layout.constant_row("player"), Some(0));
        assert_eq!(layout.constant_row("ladder7"), None);
        assert_eq!(layout.category("ThrownCoconut").unwrap().type_name, "thrown_coconut");
    }

    #[test]
    fn the_player_comes_first_and_names_are_unique() {
        assert!(ObjectLayout::new(&[spec("Ladder", 1)]).unwrap_err().contains("Player"));
        let err = ObjectLayout::new(&[spec("Player", 1), spec("Ladder", 2), spec("Ladder", 1)])
            .unwrap_err();
        assert!(err.contains("listed twice"), "{err}");
        assert!(ObjectLayout::new(&[spec("Player", 0)]).unwrap_err().contains("at least 1"));
    }

    #[test]
    fn sizes_are_optional_and_must_be_positive() {
        let mut ladder = spec("Ladder", 6);
        ladder.size = Some([8.0, 35.0]);
        let layout = ObjectLayout::new(&[spec("Player", 1), ladder.clone()]).unwrap();
        assert_eq!(layout.category("ladder").unwrap().size, Some([8.0, 35.0]));
        assert_eq!(layout.category("player").unwrap().size, None);
        assert_eq!(layout.category_index("Ladder"), Some(1));
        for bad in [[0.0, 35.0], [8.0, -1.0], [f64::NAN, 3.0]] {
            ladder.size = Some(bad);
            let err = ObjectLayout::new(&[spec("Player", 1), ladder.clone()]).unwrap_err();
            assert!(err.starts_with("objects[1].size: "), "{err}");
        }
    }
}
