//! Training configuration: presets are values of [`TrainConfig`] read from TOML.

use std::path::Path;

use nanou_data::Augment;
use serde::{Deserialize, Serialize};

use crate::run::early_stop::Goal;
use crate::error::{Result, TrainError};
use crate::models::bunet::BuNetConfig;
use crate::models::nano_u::NanoUConfig;
use crate::quant::qconv_bn::BnConfig;
use crate::run::loss::DistillLoss;
use crate::run::schedule::ScheduleConfig;

/// Hyper-parameters of one phase (teacher or student).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PhaseConfig {
    /// Maximum number of epochs.
    pub epochs: usize,
    /// Batch size.
    pub batch_size: usize,
    /// Initial AdamW learning rate.
    pub lr: f64,
    /// AdamW decoupled weight decay.
    pub weight_decay: f64,
    /// Early-stopping patience in epochs.
    pub early_stop_patience: usize,
    /// Training samples the phase sees in all, in whole epochs rounded up (0: no limit): a
    /// training split larger than `sample_budget / epochs` frames takes fewer than `epochs`
    /// passes, so that more scenes cost no more time. A preset or `--epochs` that sets the
    /// epochs without it runs exactly those.
    #[serde(default)]
    pub sample_budget: usize,
}

impl PhaseConfig {
    /// The default recipe's teacher: 20 epochs of batch 16 at lr 4e-3 (a 1/8-width BU-Net, a few
    /// minutes on 2 cores for 2,000 frames), or fewer past 28,000 samples (20 epochs of 1,400).
    pub fn teacher() -> Self {
        Self { epochs: 20, batch_size: 16, lr: 4e-3, weight_decay: 1e-3, early_stop_patience: 8, sample_budget: 28_000 }
    }

    /// The default recipe's student: 40 epochs of batch 8 (twice the updates of batch 16 at the
    /// same cost per epoch) at lr 3e-3, or fewer past 56,000 samples (40 epochs of 1,400).
    pub fn student() -> Self {
        Self { epochs: 40, batch_size: 8, lr: 3e-3, weight_decay: 1e-4, early_stop_patience: 15, sample_budget: 56_000 }
    }

    /// Epochs over a training split of `train_samples`: `epochs`, or as many whole passes as the
    /// sample budget allows (rounded up, at least one).
    pub fn epochs_for(&self, train_samples: usize) -> usize {
        match self.sample_budget {
            0 => self.epochs,
            budget => self.epochs.min(budget.div_ceil(train_samples.max(1))),
        }
    }

    /// Exactly `epochs` epochs, whatever the data's size.
    pub fn set_epochs(&mut self, epochs: usize) {
        (self.epochs, self.sample_budget) = (epochs, 0);
    }
}

impl Default for PhaseConfig {
    fn default() -> Self {
        Self::student()
    }
}

/// ReduceLROnPlateau settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlateauConfig {
    /// LR multiplier.
    pub factor: f64,
    /// Epochs without improvement.
    pub patience: usize,
    /// LR floor.
    pub min_lr: f64,
    /// The validation value watched for a plateau (default: the loss, as Keras).
    pub monitor: SelectBy,
}

impl Default for PlateauConfig {
    fn default() -> Self {
        Self { factor: 0.2, patience: 10, min_lr: 1e-6, monitor: SelectBy::ValLoss }
    }
}

/// Best of several starts for a fresh student (see [`crate::run::restarts`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RestartConfig {
    /// Candidates, from seeds `seed, seed + 1, …`; 1 = train the one seed, no probing.
    pub count: usize,
    /// Epochs each candidate trains before the best on validation is kept and continued.
    pub epochs: usize,
}

impl Default for RestartConfig {
    fn default() -> Self {
        Self { count: 1, epochs: 4 }
    }
}

/// Metric that selects the best epoch (and drives early stopping).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SelectBy {
    /// Highest validation mIoU.
    ValMiou,
    /// Lowest validation loss.
    ValLoss,
}

impl SelectBy {
    /// The metric's value from one epoch's validation.
    pub fn pick(self, val_loss: f64, val_miou: f64) -> f64 {
        match self {
            SelectBy::ValMiou => val_miou,
            SelectBy::ValLoss => val_loss,
        }
    }

    /// The metric as a value to minimize (mIoU negated), for ReduceLROnPlateau.
    pub fn to_minimize(self, val_loss: f64, val_miou: f64) -> f64 {
        match self.goal() {
            Goal::Maximize => -self.pick(val_loss, val_miou),
            Goal::Minimize => self.pick(val_loss, val_miou),
        }
    }

    /// The direction in which the metric improves.
    pub fn goal(self) -> Goal {
        match self {
            SelectBy::ValMiou => Goal::Maximize,
            SelectBy::ValLoss => Goal::Minimize,
        }
    }
}

/// A complete training configuration (a preset).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrainConfig {
    /// Human-readable preset name.
    pub name: String,
    /// Seed of initialisation, shuffling and augmentation.
    pub seed: u64,
    /// BU-Net width multiplier (1.0 = the 12.85 M-parameter teacher).
    pub teacher_width: f64,
    /// Teacher phase.
    pub teacher: PhaseConfig,
    /// Student phase.
    pub student: PhaseConfig,
    /// Best of several student starts.
    pub restarts: RestartConfig,
    /// Distillation temperature and weight.
    pub distill: DistillLoss,
    /// Which LR schedule (plateau or warm-up + cosine).
    pub schedule: ScheduleConfig,
    /// ReduceLROnPlateau settings (`schedule.kind = "plateau"`).
    pub plateau: PlateauConfig,
    /// Augmentation (the `[augment]` table holds the data crate's settings as they are).
    pub augment: Augment,
    /// Best-epoch selection.
    pub select_by: SelectBy,
    /// EMA momentum of the activation observers.
    pub observer_momentum: f32,
    /// Batch-norm running-statistics momentum of both networks (0.01 = Keras' 0.99, the
    /// paper's). Short runs need more: the running statistics that evaluation and the INT8
    /// export fold in take about `1 / bn_momentum` steps to settle.
    pub bn_momentum: f64,
    /// Use only the first N training samples (quick runs); 0 = all.
    pub max_train_samples: usize,
    /// Initial BN shift β of the student's blocks. Keras starts at 0, which zeroes half of every
    /// ReLU layer at the start; with 4 channels whole pixels go dark (every channel zero), and
    /// which ones decides the run (bench/README.md). At 1, about 84 % of the units start on.
    pub student_beta_init: f64,
}

impl Default for TrainConfig {
    /// The default recipe (`presets/default.toml` spells it out; bench/README.md has the runs
    /// behind each choice): a 1/8-width teacher, then a student whose BN shifts start at 1 so
    /// that its narrow ReLU layers start mostly alive, trained on a warm-up + cosine schedule.
    fn default() -> Self {
        Self {
            name: "default".into(),
            seed: 42,
            teacher_width: 0.125,
            teacher: PhaseConfig::teacher(),
            student: PhaseConfig::student(),
            restarts: RestartConfig::default(),
            distill: DistillLoss { temperature: 4.0, alpha: 0.5 },
            schedule: ScheduleConfig::default(),
            plateau: PlateauConfig::default(),
            // The reference's flip and colour jitter without its ±20° rotation (which did no
            // better in short probes and costs a resampling per image).
            augment: Augment { rotate_deg: 0.0, ..Augment::default() },
            select_by: SelectBy::ValMiou,
            observer_momentum: 0.05,
            bn_momentum: 0.1,
            max_train_samples: 0,
            student_beta_init: 1.0,
        }
    }
}

impl TrainConfig {
    /// Reads a TOML preset; missing fields take their defaults, unknown fields are an error.
    pub fn from_toml_file(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path)
            .map_err(|source| TrainError::Io { op: "read config", path: path.to_path_buf(), source })?;
        let config = Self::from_toml_str(&text).map_err(|reason| TrainError::Corrupt { what: "config", path: path.to_path_buf(), reason })?;
        config.validate()?;
        Ok(config)
    }

    /// Parses a TOML preset. A table names only what it changes; its other fields keep the
    /// default recipe's values for that table, so a `[teacher]` that sets only `epochs` keeps
    /// the teacher's learning rate (serde's per-type defaults could only give one for both).
    pub fn from_toml_str(text: &str) -> std::result::Result<Self, String> {
        // Parsed once as given for errors with line numbers and unknown fields named.
        toml::from_str::<Self>(text).map_err(|e| e.to_string())?;
        let given: toml::Table = toml::from_str(text).map_err(|e| e.to_string())?;
        let mut merged = toml::Table::try_from(Self::default()).map_err(|e| e.to_string())?;
        for phase in ["teacher", "student"] {
            // Epochs given without a budget are meant as given.
            if let Some(toml::Value::Table(t)) = given.get(phase)
                && t.contains_key("epochs")
                && !t.contains_key("sample_budget")
                && let Some(toml::Value::Table(m)) = merged.get_mut(phase)
            {
                m.insert("sample_budget".into(), toml::Value::Integer(0));
            }
        }
        overlay(&mut merged, given);
        merged.try_into().map_err(|e: toml::de::Error| e.to_string())
    }

    /// This configuration as it runs on a training split of `train_samples` (before
    /// `max_train_samples`): each phase's epochs fixed by its sample budget, which is then spent.
    /// What the run records and what a resumed run is compared with.
    pub fn fitted_to(&self, train_samples: usize) -> Self {
        let used = match self.max_train_samples {
            0 => train_samples,
            n => train_samples.min(n),
        };
        let mut fitted = self.clone();
        for phase in [&mut fitted.teacher, &mut fitted.student] {
            let epochs = phase.epochs_for(used);
            phase.set_epochs(epochs);
        }
        fitted
    }

    /// The teacher architecture of this configuration.
    pub fn teacher_architecture(&self) -> BuNetConfig {
        BuNetConfig::new().with_width_multiplier(self.teacher_width).with_bn_momentum(self.bn_momentum)
    }

    /// The student architecture of this configuration (only BN momentum and the initial BN
    /// shift are configurable).
    pub fn student_architecture(&self) -> NanoUConfig {
        NanoUConfig::new().with_bn(BnConfig::new().with_momentum(self.bn_momentum).with_beta_init(self.student_beta_init))
    }

    /// Range checks with the offending field named: every value of a preset, so that a typo
    /// (`hflip = 2.0`, `epochs = 0`, `lr = inf`) is an error rather than a silent behaviour.
    pub fn validate(&self) -> Result<()> {
        let bad = |field: &'static str, reason: String| Err(TrainError::Config { field, reason });
        for (name, p) in [("teacher", &self.teacher), ("student", &self.student)] {
            let field = |f: &str| format!("{name}.{f}");
            if !(1..=MAX_EPOCHS).contains(&p.epochs) {
                return bad("epochs", format!("{} = {} is outside 1..={MAX_EPOCHS}", field("epochs"), p.epochs));
            }
            if !(1..=MAX_BATCH_SIZE).contains(&p.batch_size) {
                return bad("batch_size", format!("{} = {} is outside 1..={MAX_BATCH_SIZE}", field("batch_size"), p.batch_size));
            }
            if !(p.lr > 0.0 && p.lr.is_finite()) {
                return bad("lr", format!("{} = {} must be a finite positive number", field("lr"), p.lr));
            }
            if !(p.weight_decay >= 0.0 && p.weight_decay.is_finite()) {
                return bad("weight_decay", format!("{} = {} must be finite and ≥ 0", field("weight_decay"), p.weight_decay));
            }
            if p.early_stop_patience > MAX_EPOCHS {
                return bad("early_stop_patience", format!("{} = {} is above {MAX_EPOCHS}", field("early_stop_patience"), p.early_stop_patience));
            }
        }
        if !(self.distill.temperature > 0.0 && self.distill.temperature.is_finite()) {
            return bad("distill.temperature", format!("{} must be a finite positive number", self.distill.temperature));
        }
        if !(0.0..=1.0).contains(&self.distill.alpha) {
            return bad("distill.alpha", format!("{} is outside [0, 1]", self.distill.alpha));
        }
        if !(self.teacher_width > 0.0 && self.teacher_width <= MAX_TEACHER_WIDTH) {
            return bad("teacher_width", format!("{} is outside (0, {MAX_TEACHER_WIDTH}]", self.teacher_width));
        }
        if !(self.observer_momentum > 0.0 && self.observer_momentum <= 1.0) {
            return bad("observer_momentum", format!("{} is outside (0, 1]", self.observer_momentum));
        }
        if !(self.bn_momentum > 0.0 && self.bn_momentum <= 1.0) {
            return bad("bn_momentum", format!("{} is outside (0, 1]", self.bn_momentum));
        }
        if !(self.plateau.factor > 0.0 && self.plateau.factor < 1.0) {
            return bad("plateau.factor", format!("{} is outside (0, 1)", self.plateau.factor));
        }
        if self.plateau.patience > MAX_EPOCHS {
            return bad("plateau.patience", format!("{} is above {MAX_EPOCHS}", self.plateau.patience));
        }
        if !(0.0..=1.0).contains(&self.schedule.final_lr_fraction) {
            return bad("schedule.final_lr_fraction", format!("{} is outside [0, 1]", self.schedule.final_lr_fraction));
        }
        if self.schedule.warmup_epochs > MAX_EPOCHS || self.schedule.horizon_epochs > MAX_EPOCHS {
            return bad("schedule", format!("warmup_epochs {} and horizon_epochs {} must be ≤ {MAX_EPOCHS}", self.schedule.warmup_epochs, self.schedule.horizon_epochs));
        }
        if !(self.student_beta_init.is_finite() && self.student_beta_init.abs() <= 10.0) {
            return bad("student_beta_init", format!("{} is outside [-10, 10]", self.student_beta_init));
        }
        if !(self.plateau.min_lr >= 0.0 && self.plateau.min_lr.is_finite()) {
            return bad("plateau.min_lr", format!("{} must be finite and ≥ 0", self.plateau.min_lr));
        }
        if !(1..=MAX_RESTARTS).contains(&self.restarts.count) {
            return bad("restarts.count", format!("{} is outside 1..={MAX_RESTARTS} (1 = no restarts)", self.restarts.count));
        }
        if self.restarts.count > 1 && !(1..=MAX_EPOCHS).contains(&self.restarts.epochs) {
            return bad("restarts.epochs", format!("{} is outside 1..={MAX_EPOCHS} (with restarts.count > 1)", self.restarts.epochs));
        }
        self.augment.validate().map_err(|e| match e {
            nanou_data::DataError::InvalidParameter { field, reason } => TrainError::Config { field, reason },
            other => TrainError::Config { field: "augment", reason: other.to_string() },
        })
    }
}

/// Most epochs (and epochs of patience) a phase may ask for: far beyond any real run, low
/// enough that a typo of a few extra digits is caught.
pub const MAX_EPOCHS: usize = 100_000;
/// Largest batch size (a batch is one tensor in memory).
pub const MAX_BATCH_SIZE: usize = 4096;
/// Largest BU-Net width multiplier: 4 ≈ 200 M parameters, the width scales every allocation.
pub const MAX_TEACHER_WIDTH: f64 = 4.0;
/// Most restart candidates.
pub const MAX_RESTARTS: usize = 1000;

/// Writes `top`'s values over `base`'s, table by table.
fn overlay(base: &mut toml::Table, top: toml::Table) {
    for (key, value) in top {
        match (base.get_mut(&key), value) {
            (Some(toml::Value::Table(b)), toml::Value::Table(t)) => overlay(b, t),
            (_, value) => {
                base.insert(key, value);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_parse_and_validate() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../presets");
        for (file, t, a) in [("botanic-garden.toml", 8.0, 0.3), ("tinyagri.toml", 4.0, 0.5), ("default.toml", 4.0, 0.5)] {
            let c = TrainConfig::from_toml_file(&dir.join(file)).unwrap_or_else(|e| panic!("{file}: {e}"));
            assert_eq!((c.distill.temperature, c.distill.alpha), (t, a), "{file}");
        }
    }

    /// `presets/default.toml` is the documentation of the default recipe: it must say exactly
    /// what `nanou train` does without --config.
    #[test]
    fn default_preset_file_is_the_default_config() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../presets/default.toml");
        assert_eq!(TrainConfig::from_toml_file(&path).unwrap(), TrainConfig::default());
    }

    /// The paper presets keep the paper's schedule and augmentation; only the student's BN
    /// shift comes from the default recipe.
    #[test]
    fn paper_presets_keep_the_spec_schedule() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../presets");
        for file in ["botanic-garden.toml", "tinyagri.toml"] {
            let c = TrainConfig::from_toml_file(&dir.join(file)).unwrap();
            assert_eq!(c.schedule.kind, crate::run::schedule::ScheduleKind::Plateau, "{file}");
            assert_eq!((c.plateau.factor, c.plateau.patience, c.teacher_width, c.bn_momentum), (0.2, 10, 1.0, 0.01), "{file}");
            assert_eq!((c.augment.rotate_deg, c.student.epochs, c.student_beta_init), (20.0, 200, 1.0), "{file}");
        }
    }

    /// The LR schedule watches what `[plateau] monitor` names: a rising mIoU counts as progress
    /// even while the validation loss rises.
    #[test]
    fn plateau_monitor_chooses_the_watched_value() {
        let c = TrainConfig::from_toml_str("[plateau]\nmonitor = \"val_miou\"\npatience = 1\nfactor = 0.5").unwrap();
        assert_eq!(c.plateau.monitor, SelectBy::ValMiou);
        assert_eq!(TrainConfig::default().plateau.monitor, SelectBy::ValLoss);
        assert_eq!(SelectBy::ValMiou.to_minimize(0.3, 0.8), -0.8);
        assert_eq!(SelectBy::ValLoss.to_minimize(0.3, 0.8), 0.3);
        let epochs = [(0.30, 0.70), (0.35, 0.75), (0.40, 0.80)]; // loss worsens, mIoU improves
        let lr_after = |monitor: SelectBy| {
            let mut s = crate::run::plateau::ReduceLrOnPlateau::new(1.0, c.plateau.factor, c.plateau.patience, 0.0);
            epochs.iter().fold(1.0, |_, &(loss, miou)| s.step(monitor.to_minimize(loss, miou)))
        };
        assert_eq!(lr_after(SelectBy::ValMiou), 1.0);
        assert_eq!(lr_after(SelectBy::ValLoss), 0.25);
    }

    /// A table that sets one field keeps the default recipe's other values for that table,
    /// not a generic per-type default (a teacher with the student's LR, a plateau schedule).
    #[test]
    fn a_partial_table_keeps_the_recipe_for_that_table() {
        let c = TrainConfig::from_toml_str("[teacher]\nepochs = 3\n[schedule]\nwarmup_epochs = 2\n[augment]\nhflip = 0.0").unwrap();
        let d = TrainConfig::default();
        assert_eq!(c.teacher, PhaseConfig { epochs: 3, sample_budget: 0, ..PhaseConfig::teacher() });
        assert_ne!(PhaseConfig::teacher().lr, PhaseConfig::student().lr, "the case must tell the two apart");
        assert_eq!(c.schedule, ScheduleConfig { warmup_epochs: 2, ..d.schedule.clone() });
        assert_eq!(c.augment, Augment { hflip: 0.0, ..d.augment });
        assert_eq!(TrainConfig { teacher: d.teacher.clone(), schedule: d.schedule.clone(), augment: d.augment, ..c }, d);
        let err = TrainConfig::from_toml_str("[teacher]\nlr = \"fast\"").unwrap_err();
        assert!(err.contains("line 2") && err.contains("lr"), "{err}");
    }

    /// The default recipe's budgets, worked by hand: 28,000 teacher and 56,000 student samples.
    #[test]
    fn the_sample_budget_shortens_only_larger_sets() {
        let (t, s) = (PhaseConfig::teacher(), PhaseConfig::student());
        for (frames, teacher, student) in [(840, 20, 40), (1_400, 20, 40), (2_000, 14, 28), (2_800, 10, 20), (30_000, 1, 2), (0, 20, 40)] {
            assert_eq!((t.epochs_for(frames), s.epochs_for(frames)), (teacher, student), "{frames} frames");
        }
        let fitted = TrainConfig::default().fitted_to(2_800);
        assert_eq!((fitted.teacher.epochs, fitted.student.epochs, fitted.teacher.sample_budget), (10, 20, 0));
        assert_eq!(fitted.fitted_to(1_000_000), fitted, "a fitted config stays as it is");
        // `max_train_samples` is what the run uses: 700 of the 2,800 frames.
        let capped = TrainConfig { max_train_samples: 700, ..Default::default() }.fitted_to(2_800);
        assert_eq!((capped.teacher.epochs, capped.student.epochs), (20, 40));
    }

    /// Epochs that a preset states are run as stated (the paper's 200), unless it also gives a
    /// budget; a table that leaves the epochs alone keeps the recipe's budget.
    #[test]
    fn stated_epochs_drop_the_budget() {
        let stated = TrainConfig::from_toml_str("[student]\nepochs = 200").unwrap();
        assert_eq!((stated.student.epochs_for(2_800), stated.teacher.epochs_for(2_800)), (200, 10));
        let both = TrainConfig::from_toml_str("[student]\nepochs = 200\nsample_budget = 5600").unwrap();
        assert_eq!(both.student.epochs_for(2_800), 2);
        let lr_only = TrainConfig::from_toml_str("[student]\nlr = 1e-3").unwrap();
        assert_eq!(lr_only.student.epochs_for(2_800), 20);
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../presets");
        for file in ["botanic-garden.toml", "tinyagri.toml"] {
            let c = TrainConfig::from_toml_file(&dir.join(file)).unwrap();
            assert_eq!((c.teacher.sample_budget, c.student.sample_budget), (0, 0), "{file}");
        }
        let mut p = PhaseConfig::student();
        p.set_epochs(7);
        assert_eq!(p.epochs_for(100_000), 7);
    }

    #[test]
    fn unknown_and_out_of_range_fields_are_named() {
        let err = TrainConfig::from_toml_str("bogus = 1").unwrap_err();
        assert!(err.contains("bogus"), "{err}");
        let c = TrainConfig { distill: DistillLoss { temperature: 4.0, alpha: 1.5 }, ..Default::default() };
        assert!(c.validate().unwrap_err().to_string().contains("distill.alpha"));
    }

    /// Each case is one TOML line a careless user might write; the error names its field.
    #[test]
    fn every_out_of_range_value_is_refused_by_name() {
        let cases = [
            ("[augment]\nhflip = 2.0", "augment.hflip"),
            ("[augment]\nrotate_deg = nan", "augment.rotate_deg"),
            ("[augment]\ncontrast = -0.5", "augment.contrast"),
            ("[teacher]\nepochs = 0", "teacher.epochs"),
            ("[student]\nepochs = 100000000", "student.epochs"),
            ("[student]\nbatch_size = 0", "student.batch_size"),
            ("[teacher]\nlr = inf", "teacher.lr"),
            ("[teacher]\nlr = -1e-3", "teacher.lr"),
            ("[student]\nweight_decay = inf", "student.weight_decay"),
            ("[teacher]\nearly_stop_patience = 1000000", "teacher.early_stop_patience"),
            ("[plateau]\nfactor = 1.0", "plateau.factor"),
            ("[plateau]\npatience = 1000000", "plateau.patience"),
            ("[plateau]\nmin_lr = nan", "plateau.min_lr"),
            ("[restarts]\ncount = 0", "restarts.count"),
            ("[restarts]\ncount = 2\nepochs = 0", "restarts.epochs"),
            ("[distill]\ntemperature = inf\nalpha = 0.5", "distill.temperature"),
            ("teacher_width = 1e9", "teacher_width"),
            ("teacher_width = nan", "teacher_width"),
            ("observer_momentum = 0.0", "observer_momentum"),
            ("bn_momentum = 2.0", "bn_momentum"),
            ("[schedule]\nfinal_lr_fraction = 1.5", "schedule.final_lr_fraction"),
            ("[schedule]\nwarmup_epochs = 1000000", "schedule"),
            ("student_beta_init = inf", "student_beta_init"),
        ];
        for (toml_text, field) in cases {
            let c = TrainConfig::from_toml_str(toml_text).unwrap_or_else(|e| panic!("{toml_text}: {e}"));
            let e = c.validate().map(|_| ()).unwrap_err().to_string();
            assert!(e.contains(field), "{toml_text:?} → {e}");
        }
        assert!(TrainConfig::default().validate().is_ok());
    }
}
