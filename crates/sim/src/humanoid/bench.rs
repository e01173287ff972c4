//! The humanoid disturbance benchmark (beyond the paper): the largest
//! pelvis push, force × 0.1 s in N·s, that G1 survives while standing (`g1-stand`,
//! pushed 1 s in) and while walking (`g1-walk`, pushed at 2.6 s, in the single
//! support of step 3 with the right foot in stance), sagittally (+x) and laterally
//! (+y, toward the swing foot), for each scheme × objective.
//!
//! With [`Footsteps::Adaptive`] rows (`--stepping`, DESIGN §14) the schemes with a
//! footstep-adapting form (all but E clip) also run with the MPC choosing the next
//! two footsteps and the swing foot re-targeted
//! ([`poise_humanoid::StepAdaptation`]). The humanoid has no pinned rows: its fixed
//! rows already sample supports as the plant judges them (the WBC tracks the COP
//! command, not the MPC's stage samples).
//!
//! With a phase sweep ([`HumanoidBenchConfig::push_phases`] = K, `--phase-sweep K`)
//! each walking cell is searched K times, the push starting at K instants spread
//! evenly over one step cycle (0.8 s) from 2.6 s (step 3's single support, then its double
//! support): a threshold of a chaotic closed loop at one instant says little, its
//! spread over the gait's phase says more. Standing cells keep their one instant.
//!
//! The impulse is searched with [`max_rejectable`]: a 2 N·s grid from 0 up to the
//! first fall, bisected to 0.25 N·s. A cell that falls unpushed reports `None`.
//! Cells run in parallel (rayon); each run is the full scenario to its end.

use poise_mpc_core::Output;

use super::scenario::{HumanoidScenario, PelvisPush};
use super::walk::{run_walk, FallReason, NoWalkObserver, StateSource, WalkConfig, WalkError, WalkOutcome};
use crate::benchmark::{max_rejectable, Footsteps, SearchSettings};
use crate::multibody::SensorPreset;
use poise_humanoid::{Scheme, StepAdaptation};

/// Standing or walking.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum BenchMode {
    Standing,
    Walking,
}

/// The push's direction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PushAxis {
    /// +x.
    Sagittal,
    /// +y.
    Lateral,
}

/// One column of the table.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct BenchColumn {
    pub mode: BenchMode,
    pub axis: PushAxis,
}

impl BenchColumn {
    pub const ALL: [BenchColumn; 4] = [
        BenchColumn {
            mode: BenchMode::Standing,
            axis: PushAxis::Sagittal,
        },
        BenchColumn {
            mode: BenchMode::Standing,
            axis: PushAxis::Lateral,
        },
        BenchColumn {
            mode: BenchMode::Walking,
            axis: PushAxis::Sagittal,
        },
        BenchColumn {
            mode: BenchMode::Walking,
            axis: PushAxis::Lateral,
        },
    ];

    /// "stand x", "walk y", ...
    pub fn label(&self) -> &'static str {
        match (self.mode, self.axis) {
            (BenchMode::Standing, PushAxis::Sagittal) => "stand x",
            (BenchMode::Standing, PushAxis::Lateral) => "stand y",
            (BenchMode::Walking, PushAxis::Sagittal) => "walk x",
            (BenchMode::Walking, PushAxis::Lateral) => "walk y",
        }
    }

    /// "stand-x", "walk-y", ...: the label as one command-line word.
    pub fn name(&self) -> &'static str {
        match (self.mode, self.axis) {
            (BenchMode::Standing, PushAxis::Sagittal) => "stand-x",
            (BenchMode::Standing, PushAxis::Lateral) => "stand-y",
            (BenchMode::Walking, PushAxis::Sagittal) => "walk-x",
            (BenchMode::Walking, PushAxis::Lateral) => "walk-y",
        }
    }

    /// When the push starts by default, s: 1 s into standing, 2.6 s into walking.
    pub fn push_start(&self) -> f64 {
        match self.mode {
            BenchMode::Standing => 1.0,
            BenchMode::Walking => 2.6,
        }
    }

    /// The scenario with a push of `impulse` N·s starting at `start` s.
    pub fn scenario(&self, impulse: f64, start: f64, duration: f64) -> HumanoidScenario {
        let name = match self.mode {
            BenchMode::Standing => "g1-stand",
            BenchMode::Walking => "g1-walk",
        };
        let push =
            (impulse > 0.0).then(|| PelvisPush::impulse(impulse, start, duration, self.axis == PushAxis::Lateral));
        HumanoidScenario::preset(name)
            .expect("built-in scenario")
            .with_push(push)
    }
}

impl std::str::FromStr for BenchColumn {
    type Err = String;
    /// The inverse of [`BenchColumn::name`] (surrounding spaces ignored).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        BenchColumn::ALL
            .into_iter()
            .find(|c| c.name() == s.trim())
            .ok_or_else(|| format!("unknown column `{s}` (stand-x, stand-y, walk-x, walk-y)"))
    }
}

/// The CLI's choices: [`BenchColumn::name`]s.
#[cfg(feature = "clap")]
impl clap::ValueEnum for BenchColumn {
    fn value_variants<'a>() -> &'a [Self] {
        &BenchColumn::ALL
    }

    fn to_possible_value(&self) -> Option<clap::builder::PossibleValue> {
        Some(clap::builder::PossibleValue::new(self.name()))
    }
}

poise_settings::settings! {
    /// What the benchmark runs. `Default`: C, D, E and E clip, COP and CP, all four
    /// columns, 0.1 s pushes, a 2 N·s grid bisected to 0.25 N·s, up to 40 N·s, on
    /// the ground truth. Each cell
    /// builds its own walks, so no field is fixed at setup.
    #[derive(Debug, Clone, serde::Serialize)]
    pub struct HumanoidBenchConfig => WalkError {
        pub schemes: Vec<Scheme> = vec![
            Scheme::Formulation(poise_mpc_core::Formulation::C),
            Scheme::Formulation(poise_mpc_core::Formulation::D),
            Scheme::Formulation(poise_mpc_core::Formulation::E),
            Scheme::EClip,
        ],
        pub objectives: Vec<Output> = vec![Output::Cop, Output::Cp],
        pub columns: Vec<BenchColumn> = BenchColumn::ALL.to_vec(),
        /// Push duration, s.
        pub push_duration: f64 = 0.1,
        /// The impulse search, N·s.
        pub search: SearchSettings = SearchSettings {
            grid_step: 2.0,
            resolution: 0.25,
            max: 40.0,
        },
        /// What the controller reads (DESIGN §13): the truth, or the sensors
        /// (`sensors`, seeded with `sensor_seed`) through the state estimator.
        pub state: StateSource = StateSource::Truth,
        pub sensors: SensorPreset = SensorPreset::Realistic,
        pub sensor_seed: u64 = 1,
        /// The footstep rows: fixed, adaptive (pinned is refused: see the module docs).
        pub footsteps: Vec<Footsteps> = vec![Footsteps::Fixed],
        /// The adaptation of the adaptive rows.
        pub stepping: StepAdaptation = StepAdaptation::default(),
        /// Push instants per walking cell over one step cycle (module docs); 1: at
        /// 2.6 s only.
        pub push_phases: usize = 1,
    }
}

impl HumanoidBenchConfig {
    /// Refuses pinned rows; each walk checks its own settings.
    pub fn validate(&self) -> Result<(), WalkError> {
        if !(1..=Self::MAX_PUSH_PHASES).contains(&self.push_phases) {
            return Err(WalkError::BadPushPhases(self.push_phases));
        }
        if self.footsteps.contains(&Footsteps::Pinned) {
            return Err(WalkError::Unsupported(
                "pinned footsteps are a LIPM benchmark row (bench-disturbance --stepping)",
            ));
        }
        Ok(())
    }

    /// The most push instants a walking cell may be searched at.
    pub const MAX_PUSH_PHASES: usize = 64;

    /// The push instants of `column`, s.
    pub fn push_starts(&self, column: BenchColumn) -> Vec<f64> {
        let phases = match column.mode {
            BenchMode::Standing => 1,
            BenchMode::Walking => self.push_phases.max(1),
        };
        // The walks' step cycle: single then double support (WalkConfig's timing).
        let timing = poise_humanoid::WalkingConfig::default().timing;
        let cycle = (timing.single_support + timing.double_support) / phases as f64;
        (0..phases).map(|i| column.push_start() + i as f64 * cycle).collect()
    }
}

/// One cell: a scheme × objective × column (× push instant).
#[derive(Debug, Clone, serde::Serialize)]
pub struct HumanoidCell {
    pub scheme: Scheme,
    pub objective: Output,
    pub column: BenchColumn,
    pub footsteps: Footsteps,
    /// When the push started, s.
    pub push_start: f64,
    /// The largest impulse survived, N·s; `None` if the unpushed run falls.
    pub max_impulse: Option<f64>,
    /// The smallest impulse that failed and why.
    pub first_failure: Option<(f64, String)>,
    pub runs: usize,
}

/// Runs every cell; `on_cell` is called as each one finishes (from worker threads).
pub fn bench_humanoid(
    config: &HumanoidBenchConfig,
    on_cell: &(dyn Fn(&HumanoidCell) + Sync),
) -> Result<Vec<HumanoidCell>, WalkError> {
    use rayon::prelude::*;
    config.validate()?;
    let mut jobs = Vec::new();
    for &footsteps in &config.footsteps {
        for &scheme in config.schemes.iter().filter(|&&s| footsteps.applies_to(s)) {
            for &objective in &config.objectives {
                for &column in &config.columns {
                    for start in config.push_starts(column) {
                        jobs.push((scheme, objective, column, footsteps, start));
                    }
                }
            }
        }
    }
    jobs.par_iter()
        .map(|&(scheme, objective, column, footsteps, start)| {
            let mut error = None;
            let search = max_rejectable(&config.search, |impulse| {
                let mut walk = WalkConfig::new(column.scenario(impulse, start, config.push_duration));
                walk.scheme = scheme;
                walk.objective = objective;
                walk.state = config.state;
                walk.sensors = config.sensors;
                walk.sensor_seed = config.sensor_seed;
                walk.stepping = (footsteps == Footsteps::Adaptive).then_some(config.stepping);
                match run_walk(&walk, &mut NoWalkObserver) {
                    Ok(r) => match r.outcome {
                        WalkOutcome::Survived => Ok(()),
                        WalkOutcome::Fell { reason, .. } => Err(reason),
                        // The bench's walks have no observer that stops them.
                        WalkOutcome::Interrupted { .. } => Err(FallReason::Controller {
                            message: "interrupted".into(),
                        }),
                    },
                    Err(e) => {
                        error.get_or_insert(e);
                        Err(FallReason::Controller {
                            message: "setup error".into(),
                        })
                    }
                }
            });
            if let Some(e) = error {
                return Err(e);
            }
            let cell = HumanoidCell {
                scheme,
                objective,
                column,
                footsteps,
                push_start: start,
                max_impulse: search.max_accel,
                first_failure: search.first_failure.map(|(i, f)| (i, f.describe())),
                runs: search.runs,
            };
            on_cell(&cell);
            Ok(cell)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bench_columns_parse_their_names() {
        for column in BenchColumn::ALL {
            assert_eq!(column.name().parse::<BenchColumn>(), Ok(column));
            assert_eq!(column.name().replace('-', " "), column.label());
        }
        assert!("stand-z".parse::<BenchColumn>().is_err());
    }

    #[test]
    fn a_phase_sweep_spreads_the_walking_pushes_over_one_step_cycle() {
        let config = HumanoidBenchConfig {
            push_phases: 4,
            ..HumanoidBenchConfig::default()
        };
        let [stand, _, walk, _] = BenchColumn::ALL;
        assert_eq!(config.push_starts(stand), vec![1.0]);
        let starts = config.push_starts(walk);
        assert_eq!(starts.len(), 4);
        for (i, t) in starts.iter().enumerate() {
            assert!((t - (2.6 + 0.2 * i as f64)).abs() < 1e-12, "{starts:?}");
        }
        assert_eq!(HumanoidBenchConfig::default().push_starts(walk), vec![2.6]);
        for bad in [0, HumanoidBenchConfig::MAX_PUSH_PHASES + 1] {
            let config = HumanoidBenchConfig {
                push_phases: bad,
                ..HumanoidBenchConfig::default()
            };
            assert!(matches!(config.validate(), Err(WalkError::BadPushPhases(_))));
        }
        let pinned = HumanoidBenchConfig {
            footsteps: vec![Footsteps::Pinned],
            ..HumanoidBenchConfig::default()
        };
        assert!(matches!(pinned.validate(), Err(WalkError::Unsupported(_))));
    }
}
