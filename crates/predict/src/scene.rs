//! The five ETH/UCY scenes and their leave-one-scene-out splits.
//!
//! | scene | test files | |
//! |---|---|---|
//! | ETH | `biwi_eth.txt` | |
//! | HOTEL | `biwi_hotel.txt` | |
//! | UNIV | `students001.txt`, `students003.txt` | |
//! | ZARA1 | `crowds_zara01.txt` | |
//! | ZARA2 | `crowds_zara02.txt` | |
//!
//! The two extra UCY sequences, `uni_examples.txt` and `crowds_zara03.txt`, are never test data;
//! **our choice**: they are in the training data of every split (UNIV's included: they are
//! different recordings, though `uni_examples` shares UNIV's place and `crowds_zara03` shares
//! ZARA's). Training for scene `S` = every file except `S`'s test files.

use std::path::{Path, PathBuf};

/// One of the five standard scenes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Scene {
    /// ETH (BIWI `biwi_eth`).
    Eth,
    /// HOTEL (BIWI `biwi_hotel`).
    Hotel,
    /// UNIV (UCY `students001`, `students003`).
    Univ,
    /// ZARA1 (UCY `crowds_zara01`).
    Zara1,
    /// ZARA2 (UCY `crowds_zara02`).
    Zara2,
}

/// Extra sequences used for training only.
pub const EXTRA_TRAINING_FILES: [&str; 2] = ["uni_examples.txt", "crowds_zara03.txt"];

impl Scene {
    /// All five, in the order of the literature's tables.
    pub const ALL: [Scene; 5] = [
        Scene::Eth,
        Scene::Hotel,
        Scene::Univ,
        Scene::Zara1,
        Scene::Zara2,
    ];

    /// Lower-case name (`eth`, `hotel`, `univ`, `zara1`, `zara2`).
    pub fn name(self) -> &'static str {
        match self {
            Scene::Eth => "eth",
            Scene::Hotel => "hotel",
            Scene::Univ => "univ",
            Scene::Zara1 => "zara1",
            Scene::Zara2 => "zara2",
        }
    }

    /// Parses a lower- or upper-case name.
    pub fn from_name(name: &str) -> Option<Scene> {
        Scene::ALL
            .into_iter()
            .find(|s| s.name().eq_ignore_ascii_case(name))
    }

    /// The test files of this scene (names inside `datasets/eth-ucy/`).
    pub fn test_files(self) -> &'static [&'static str] {
        match self {
            Scene::Eth => &["biwi_eth.txt"],
            Scene::Hotel => &["biwi_hotel.txt"],
            Scene::Univ => &["students001.txt", "students003.txt"],
            Scene::Zara1 => &["crowds_zara01.txt"],
            Scene::Zara2 => &["crowds_zara02.txt"],
        }
    }

    /// The training files when this scene is held out: the other scenes' files and the extras.
    pub fn training_files(self) -> Vec<&'static str> {
        Scene::ALL
            .into_iter()
            .filter(|&s| s != self)
            .flat_map(|s| s.test_files().iter().copied())
            .chain(EXTRA_TRAINING_FILES)
            .collect()
    }

    /// The scene whose test data a tracks file is, from its file name (`biwi_eth.txt` -> ETH,
    /// `students003.txt` -> UNIV); `None` for other names (e.g. the extra sequences).
    ///
    /// # Example
    /// ```
    /// use cpnav_predict::Scene;
    /// assert_eq!(Scene::of_tracks_file("data/crowds_zara02.txt"), Some(Scene::Zara2));
    /// assert_eq!(Scene::of_tracks_file("uni_examples.txt"), None);
    /// ```
    pub fn of_tracks_file(path: impl AsRef<Path>) -> Option<Scene> {
        let name = path.as_ref().file_name()?.to_str()?;
        Scene::ALL
            .into_iter()
            .find(|s| s.test_files().contains(&name))
    }

    /// The file name of the shipped LSTM model trained with this scene held out.
    pub fn model_file_name(self) -> String {
        format!("lstm-{}.safetensors", self.name())
    }
}

impl std::fmt::Display for Scene {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.name().to_ascii_uppercase())
    }
}

/// The project's `datasets/` folder of the source tree (fixed at compile time), unless the
/// environment variable `CPNAV_DATASETS` names another. A crate that depends on a published
/// `cpnav-predict` has no such folder: it sets `CPNAV_DATASETS` or passes its own paths to
/// the loaders ([`crate::Tracks::read`] and friends); the LSTM weights need no folder
/// ([`crate::lstm::LstmPredictor::shipped`]).
pub fn datasets_dir() -> PathBuf {
    match std::env::var_os("CPNAV_DATASETS") {
        Some(p) => PathBuf::from(p),
        None => Path::new(env!("CARGO_MANIFEST_DIR")).join("../../datasets"),
    }
}

/// `datasets/eth-ucy/`.
pub fn eth_ucy_dir() -> PathBuf {
    datasets_dir().join("eth-ucy")
}

/// `crates/predict/models/` of the source tree, where the shipped LSTM weights live (they are
/// compiled into the crate; `cargo xtask train-predictor` writes new ones here).
pub fn models_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("models")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splits_are_disjoint_and_complete() {
        for s in Scene::ALL {
            let train = s.training_files();
            assert_eq!(train.len() + s.test_files().len(), 8);
            for f in s.test_files() {
                assert!(!train.contains(f));
                assert_eq!(Scene::of_tracks_file(f), Some(s));
            }
            assert_eq!(Scene::from_name(&s.to_string()), Some(s));
        }
    }
}
