//! Which primitive set a lattice uses: `--primitives paper|FILE.json|FILE.mprim`, and reading
//! a primitive file by its extension.

use std::fmt;
use std::path::{Path, PathBuf};

use super::raw::PrimitiveFileError;
use super::set::PrimitiveSet;

/// The nominal angular speed ω of a turn in place, rad/s (`--angular-speed`).
pub const DEFAULT_ANGULAR_SPEED: f64 = 1.0;

/// Which primitive set the lattice uses: the value of `--primitives`.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub enum PrimitiveChoice {
    /// The paper's seven primitives at four headings (the default).
    #[default]
    Paper,
    /// A Nav2 lattice JSON (`.json`) or SBPL (`.mprim`) file.
    File(PathBuf),
}

impl PrimitiveChoice {
    /// `paper`, or the file's path.
    pub fn parse(value: &str) -> Result<Self, PrimitiveFileError> {
        if value == "paper" {
            return Ok(Self::Paper);
        }
        let path = PathBuf::from(value);
        match extension(&path).as_deref() {
            Some("json") | Some("mprim") => Ok(Self::File(path)),
            _ => Err(PrimitiveFileError::new(
                &path,
                None,
                "--primitives: expected `paper`, a Nav2 lattice `.json` file or an SBPL `.mprim` file",
            )),
        }
    }

    /// Whether this is the paper's set.
    pub fn is_paper(&self) -> bool {
        matches!(self, Self::Paper)
    }

    /// The set: the paper's, or the file's read with angular speed `omega` for turns in place.
    pub fn load(&self, omega: f64) -> Result<PrimitiveSet, PrimitiveFileError> {
        match self {
            Self::Paper => Ok(PrimitiveSet::paper()),
            Self::File(path) => load(path, omega),
        }
    }
}

impl fmt::Display for PrimitiveChoice {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Paper => f.write_str("paper"),
            Self::File(p) => write!(f, "{}", p.display()),
        }
    }
}

impl std::str::FromStr for PrimitiveChoice {
    type Err = PrimitiveFileError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::parse(s)
    }
}

impl serde::Serialize for PrimitiveChoice {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&self.to_string())
    }
}

impl<'de> serde::Deserialize<'de> for PrimitiveChoice {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        Self::parse(&s).map_err(serde::de::Error::custom)
    }
}

pub(crate) fn extension(path: &Path) -> Option<String> {
    path.extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
}

/// Read a primitive file by its extension: `.json` Nav2, `.mprim` SBPL.
pub fn load(path: &Path, omega: f64) -> Result<PrimitiveSet, PrimitiveFileError> {
    if !(omega.is_finite() && omega > 0.0) {
        return Err(PrimitiveFileError::new(
            path,
            None,
            format!("--angular-speed {omega}: expected a positive number of rad/s"),
        ));
    }
    let text = std::fs::read(path)
        .map_err(|e| PrimitiveFileError::new(path, None, format!("cannot read: {e}")))?;
    let text = String::from_utf8(text)
        .map_err(|_| PrimitiveFileError::new(path, None, "is not UTF-8 text"))?;
    match extension(path).as_deref() {
        Some("json") => super::nav2::parse(&text, path, omega),
        Some("mprim") => super::sbpl::parse(&text, path, omega),
        _ => Err(PrimitiveFileError::new(
            path,
            None,
            "expected a Nav2 lattice `.json` file or an SBPL `.mprim` file",
        )),
    }
}
