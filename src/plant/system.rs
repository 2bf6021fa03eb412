//! The simulated plants behind one face: which plant ([`System`]), its parameters
//! ([`PlantParameters`]) and a run of it ([`SimulatedPlant`]), with signals as plain rows of
//! numbers, so that the data, the experiments and the simulator service need not know which
//! plant they drive.

use super::{quadtank, reactor2, DriftSchedule, NamedParameters, Shape};
use crate::signals::{Signal, Signals};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// A simulated benchmark plant.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum System {
    /// Reactor 2 of the paper (eq. 7, Table I).
    #[default]
    Reactor2,
    /// The quadruple tank at its minimum-phase point P− (Johansson 2000).
    Quadtank,
}

/// A parameter name the plant does not have.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{system} has no parameter '{name}' (it has: {})", system.parameter_names().join(", "))]
pub struct UnknownParameter {
    /// The plant.
    pub system: System,
    /// The name asked for.
    pub name: String,
}

/// A plant name that is not a simulated plant.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown plant '{0}' (known: reactor2, quadtank)")]
pub struct UnknownSystem(pub String);

impl System {
    /// Every simulated plant.
    pub const ALL: [System; 2] = [System::Reactor2, System::Quadtank];

    /// Its name in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            System::Reactor2 => "reactor2",
            System::Quadtank => "quadtank",
        }
    }

    /// Its signals: names, units, input ranges (those of its excitation) and τ.
    pub fn signals(self) -> Signals {
        match self {
            System::Reactor2 => Signals::reactor2(),
            System::Quadtank => {
                let volts = |name: &str| Signal {
                    name: name.into(),
                    unit: "V".into(),
                    min: Some(2.0),
                    max: Some(4.0),
                };
                let level =
                    |name: &str| Signal { name: name.into(), unit: "cm".into(), min: None, max: None };
                Signals {
                    name: "quadtank".into(),
                    tau: quadtank::TAU,
                    time_column: None,
                    inputs: vec![volts("v1"), volts("v2")],
                    outputs: vec![level("h1"), level("h2")],
                }
            }
        }
    }

    /// Names of its parameters, as drift files and messages spell them.
    pub fn parameter_names(self) -> Vec<&'static str> {
        match self {
            System::Reactor2 => reactor2::ParameterName::ALL.iter().map(|p| p.as_str()).collect(),
            System::Quadtank => quadtank::Parameters::NAMES.to_vec(),
        }
    }

    /// Its nominal parameters.
    pub fn nominal(self) -> PlantParameters {
        match self {
            System::Reactor2 => PlantParameters::Reactor2(reactor2::Parameters::NOMINAL),
            System::Quadtank => PlantParameters::Quadtank(quadtank::Parameters::NOMINAL),
        }
    }

    /// Number of states.
    pub fn n_states(self) -> usize {
        match self {
            System::Reactor2 => reactor2::N_OUTPUTS,
            System::Quadtank => quadtank::N_STATES,
        }
    }

    /// The state a run starts from when nothing else is said.
    pub fn default_initial_state(self) -> Vec<f64> {
        match self {
            System::Reactor2 => reactor2::DEFAULT_INITIAL_STATE.to_vec(),
            System::Quadtank => quadtank::DEFAULT_INITIAL_STATE.to_vec(),
        }
    }

    /// The benchmark's drift: kA 0.336 → 0.326 over [100, 200] s for reactor 2 (the paper's),
    /// pump 1 wearing, k1 3.33 → 2.83 over [1000, 2000] s, for the quadruple tank.
    pub fn benchmark_drift(self) -> DriftSchedule {
        match self {
            System::Reactor2 => DriftSchedule::paper(),
            System::Quadtank => DriftSchedule {
                drift: vec![super::Change {
                    parameter: "k1".into(),
                    shape: Shape::Ramp { t_start: 1000.0, t_end: 2000.0, from: Some(3.33), to: 2.83 },
                }],
            },
        }
    }

    /// The parameters of the drift split: the nominal plant at the end of its benchmark drift.
    pub fn drifted(self) -> PlantParameters {
        self.benchmark_drift().parameters_at(&self.nominal(), f64::INFINITY)
    }

    /// Checks that every parameter a drift changes is one of this plant's.
    ///
    /// # Errors
    /// The first unknown name.
    pub fn check_drift(self, drift: &DriftSchedule) -> Result<(), UnknownParameter> {
        self.check_names(drift.drift.iter().map(|c| c.parameter.as_str()))
    }

    /// Checks that every name is one of this plant's parameters.
    ///
    /// # Errors
    /// The first unknown name.
    pub fn check_names<'a>(self, names: impl IntoIterator<Item = &'a str>) -> Result<(), UnknownParameter> {
        let known = self.parameter_names();
        match names.into_iter().find(|n| !known.contains(n)) {
            Some(name) => Err(UnknownParameter { system: self, name: name.into() }),
            None => Ok(()),
        }
    }

    /// The plant with `base` parameters and `drift` on top.
    ///
    /// # Errors
    /// A drift of a parameter this plant lacks.
    ///
    /// # Panics
    /// When `base` is another plant's parameters.
    pub fn plant(
        self,
        base: PlantParameters,
        drift: DriftSchedule,
    ) -> Result<SimulatedPlant, UnknownParameter> {
        self.check_drift(&drift)?;
        Ok(match (self, base) {
            (System::Reactor2, PlantParameters::Reactor2(base)) => {
                SimulatedPlant::Reactor2(reactor2::Plant { base, drift })
            }
            (System::Quadtank, PlantParameters::Quadtank(base)) => {
                SimulatedPlant::Quadtank(quadtank::Plant { base, drift })
            }
            (system, base) => panic!("{system} given the parameters of {}", base.system()),
        })
    }
}

impl fmt::Display for System {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for System {
    type Err = UnknownSystem;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        System::ALL.into_iter().find(|p| p.name() == s).ok_or_else(|| UnknownSystem(s.into()))
    }
}

/// One simulated plant's parameters. In JSON the plant's own object (reactor 2's Table I
/// fields, or the quadruple tank's), told apart by their names.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(untagged)]
pub enum PlantParameters {
    /// Reactor 2's.
    Reactor2(reactor2::Parameters),
    /// The quadruple tank's.
    Quadtank(quadtank::Parameters),
}

impl PlantParameters {
    /// Whose parameters these are.
    pub fn system(&self) -> System {
        match self {
            PlantParameters::Reactor2(_) => System::Reactor2,
            PlantParameters::Quadtank(_) => System::Quadtank,
        }
    }
}

impl NamedParameters for PlantParameters {
    fn get_named(&self, name: &str) -> Option<f64> {
        match self {
            PlantParameters::Reactor2(p) => p.get_named(name),
            PlantParameters::Quadtank(p) => p.get_named(name),
        }
    }

    fn set_named(&mut self, name: &str, value: f64) -> bool {
        match self {
            PlantParameters::Reactor2(p) => p.set_named(name, value),
            PlantParameters::Quadtank(p) => p.set_named(name, value),
        }
    }
}

/// A run of a simulated plant, stepped with rows of numbers in its signals' order.
#[derive(Debug, Clone)]
pub enum SimulatedPlant {
    /// Reactor 2.
    Reactor2(reactor2::Plant),
    /// The quadruple tank.
    Quadtank(quadtank::Plant),
}

impl SimulatedPlant {
    /// Which plant.
    pub fn system(&self) -> System {
        match self {
            SimulatedPlant::Reactor2(_) => System::Reactor2,
            SimulatedPlant::Quadtank(_) => System::Quadtank,
        }
    }

    /// The parameters in force at time `t`.
    pub fn parameters_at(&self, t: f64) -> PlantParameters {
        match self {
            SimulatedPlant::Reactor2(p) => PlantParameters::Reactor2(p.parameters_at(t)),
            SimulatedPlant::Quadtank(p) => PlantParameters::Quadtank(p.parameters_at(t)),
        }
    }

    /// The same plant with other base parameters and no drift.
    pub fn frozen(&self, base: PlantParameters) -> SimulatedPlant {
        self.system().plant(base, DriftSchedule::none()).expect("no drift names no parameter")
    }

    /// Time of sample k on this plant's clock (exact for both plants' τ).
    pub fn sample_time(&self, k: usize) -> f64 {
        match self {
            SimulatedPlant::Reactor2(_) => reactor2::Plant::sample_time(k),
            SimulatedPlant::Quadtank(_) => quadtank::Plant::sample_time(k),
        }
    }

    /// State at t_k + τ from state `x` at t_k, input `u` held over the sample.
    ///
    /// # Panics
    /// When `x` or `u` has not the plant's size.
    pub fn step(&self, x: &[f64], u: &[f64], t_k: f64) -> Vec<f64> {
        match self {
            SimulatedPlant::Reactor2(p) => p.step(&fixed(x), &fixed(u), t_k).to_vec(),
            SimulatedPlant::Quadtank(p) => p.step(&fixed(x), &fixed(u), t_k).to_vec(),
        }
    }

    /// The measured outputs of state `x`.
    pub fn output(&self, x: &[f64]) -> Vec<f64> {
        match self {
            SimulatedPlant::Reactor2(_) => x.to_vec(),
            SimulatedPlant::Quadtank(_) => quadtank::output(&fixed(x)).to_vec(),
        }
    }

    /// Outputs y_0 … y_{T-1} from state `x0` at t = 0 driven by `inputs` (y_k before u_k acts).
    ///
    /// # Panics
    /// When `x0` or an input row has not the plant's size.
    pub fn simulate(&self, x0: &[f64], inputs: &[Vec<f64>]) -> Vec<Vec<f64>> {
        match self {
            SimulatedPlant::Reactor2(p) => {
                let inputs: Vec<reactor2::Input> = inputs.iter().map(|u| fixed(u)).collect();
                reactor2::simulate(p, &fixed(x0), &inputs).into_iter().map(Vec::from).collect()
            }
            SimulatedPlant::Quadtank(p) => {
                let inputs: Vec<quadtank::Input> = inputs.iter().map(|u| fixed(u)).collect();
                quadtank::simulate(p, &fixed(x0), &inputs).into_iter().map(Vec::from).collect()
            }
        }
    }
}

/// A row as the plant's own array. Rows come sized by the plant's signals, so a wrong length is
/// a caller's bug.
fn fixed<const N: usize>(row: &[f64]) -> [f64; N] {
    row.try_into().unwrap_or_else(|_| panic!("a row of {} values where the plant has {N}", row.len()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_plant_knows_its_names_and_refuses_others() {
        for system in System::ALL {
            assert_eq!(system.name().parse::<System>(), Ok(system));
            assert!(system.check_drift(&system.benchmark_drift()).is_ok());
            let signals = system.signals().validate().unwrap();
            assert_eq!(system.default_initial_state().len(), system.n_states());
            assert!(signals.n_outputs() <= system.n_states());
        }
        let err = System::Quadtank.check_drift(&DriftSchedule::paper()).unwrap_err();
        assert!(err.to_string().contains("'kA'") && err.to_string().contains("k1"), "{err}");
        assert_eq!(System::Quadtank.drifted().get_named("k1"), Some(2.83));
        assert_eq!(System::Reactor2.drifted().get_named("kA"), Some(0.326));
        assert!("reactor3".parse::<System>().is_err());
    }

    #[test]
    fn parameters_in_json_are_the_plants_own_objects() {
        for system in System::ALL {
            let json = serde_json::to_string(&system.nominal()).unwrap();
            let back: PlantParameters = serde_json::from_str(&json).unwrap();
            assert_eq!(back, system.nominal());
        }
    }

    #[test]
    fn rows_step_as_the_arrays_do() {
        let plant = System::Reactor2.plant(System::Reactor2.nominal(), DriftSchedule::paper()).unwrap();
        let x0 = System::Reactor2.default_initial_state();
        let u = vec![vec![25.0, 0.6, 0.35, 420.0, 5.0, 10.0]; 3];
        let rows = plant.simulate(&x0, &u);
        let direct = reactor2::simulate(
            &reactor2::Plant::with_drift(DriftSchedule::paper()),
            &reactor2::DEFAULT_INITIAL_STATE,
            &[[25.0, 0.6, 0.35, 420.0, 5.0, 10.0]; 3],
        );
        assert_eq!(rows, direct.iter().map(|y| y.to_vec()).collect::<Vec<_>>());
        let tank = System::Quadtank.plant(System::Quadtank.nominal(), DriftSchedule::none()).unwrap();
        assert_eq!(
            tank.simulate(&System::Quadtank.default_initial_state(), &[vec![3.0, 3.0]])[0],
            [12.4, 12.7]
        );
    }
}
