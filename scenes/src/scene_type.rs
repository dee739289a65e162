//! Scene types and lighting conditions, with their CLI names.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// The six PanoMMOcc scene types.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SceneType {
    Campus,
    UrbanStreet,
    Residential,
    GreenSpace,
    Rural,
    Forest,
}

impl SceneType {
    /// All scene types, in the order the default config cycles through them.
    pub const ALL: [SceneType; 6] = [
        SceneType::Campus,
        SceneType::UrbanStreet,
        SceneType::Residential,
        SceneType::GreenSpace,
        SceneType::Rural,
        SceneType::Forest,
    ];

    /// The CLI and directory name, e.g. `urban-street`.
    pub fn name(self) -> &'static str {
        match self {
            SceneType::Campus => "campus",
            SceneType::UrbanStreet => "urban-street",
            SceneType::Residential => "residential",
            SceneType::GreenSpace => "green-space",
            SceneType::Rural => "rural",
            SceneType::Forest => "forest",
        }
    }
}

impl fmt::Display for SceneType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for SceneType {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        SceneType::ALL
            .iter()
            .copied()
            .find(|t| t.name() == s)
            .ok_or_else(|| {
                let names: Vec<&str> = SceneType::ALL.iter().map(|t| t.name()).collect();
                format!(
                    "unknown scene type '{s}' (expected one of {})",
                    names.join(", ")
                )
            })
    }
}

/// Day or night.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Lighting {
    Day,
    Night,
}

impl Lighting {
    /// `day` or `night`.
    pub fn name(self) -> &'static str {
        match self {
            Lighting::Day => "day",
            Lighting::Night => "night",
        }
    }
}

impl fmt::Display for Lighting {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Lighting {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "day" => Ok(Lighting::Day),
            "night" => Ok(Lighting::Night),
            _ => Err(format!("unknown lighting '{s}' (expected day or night)")),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_parse_back() {
        for t in SceneType::ALL {
            assert_eq!(t.name().parse::<SceneType>().unwrap(), t);
        }
        assert!("urban_street".parse::<SceneType>().is_err());
        assert_eq!("night".parse::<Lighting>().unwrap(), Lighting::Night);
        assert!("dusk".parse::<Lighting>().is_err());
    }
}
