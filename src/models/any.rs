//! One type for a model of any family, and its self-describing file form.
//!
//! Services and the trainer pick the family at run time from configuration,
//! and models are stored on disk between offline training and online
//! adaptation, so they need a closed enum with serde support. Loading goes
//! through [`SerializedModel`] and is fully validated (sizes against the
//! config, finiteness, family-specific fixed data): a bad file is a
//! [`ModelError`], never a panic or a silently inconsistent model.
//!
//! The JSON form is
//! `{"family": "lstm", "config": {...}, "n_inputs": 6, "n_outputs": 4,
//! "theta": [...], "fixed": {...}}`, with `fixed` holding the reservoir of an
//! ESN and absent for the other families.

use serde::{Deserialize, Serialize};

use super::equations::StepAdjoint;
use super::error::ModelError;
use super::esn::{Esn, EsnConfig, Reservoir};
use super::gru::{Gru, GruConfig};
use super::lstm::{Lstm, LstmConfig};
use super::nnarx::{Nnarx, NnarxConfig};
use super::traits::{Family, RecurrentModel};

/// A family together with its size configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "family", content = "config", rename_all = "lowercase")]
pub enum ModelConfig {
    /// LSTM sizes.
    Lstm(LstmConfig),
    /// GRU sizes.
    Gru(GruConfig),
    /// NNARX lag and layer widths.
    Nnarx(NnarxConfig),
    /// ESN reservoir recipe.
    Esn(EsnConfig),
}

impl ModelConfig {
    /// The family's default configuration.
    pub fn default_for(family: Family) -> Self {
        match family {
            Family::Lstm => Self::Lstm(LstmConfig::default()),
            Family::Gru => Self::Gru(GruConfig::default()),
            Family::Nnarx => Self::Nnarx(NnarxConfig::default()),
            Family::Esn => Self::Esn(EsnConfig::default()),
        }
    }

    /// Which family this configures.
    pub fn family(&self) -> Family {
        match self {
            Self::Lstm(_) => Family::Lstm,
            Self::Gru(_) => Family::Gru,
            Self::Nnarx(_) => Family::Nnarx,
            Self::Esn(_) => Family::Esn,
        }
    }
}

/// The on-disk form of an [`AnyModel`]; see the module documentation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SerializedModel {
    /// Family and configuration (`"family"` and `"config"` keys).
    #[serde(flatten)]
    pub config: ModelConfig,
    /// Number of inputs.
    pub n_inputs: usize,
    /// Number of outputs.
    pub n_outputs: usize,
    /// Trainable parameters in the family's documented layout.
    pub theta: Vec<f64>,
    /// Fixed, untrained data (the ESN reservoir).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fixed: Option<Reservoir>,
}

/// A model of any family; implements [`RecurrentModel`] by dispatch.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "SerializedModel", into = "SerializedModel")]
pub enum AnyModel {
    /// An LSTM.
    Lstm(Lstm),
    /// A GRU.
    Gru(Gru),
    /// An NNARX.
    Nnarx(Nnarx),
    /// An ESN.
    Esn(Esn),
}

macro_rules! dispatch {
    ($self:expr, $m:ident => $body:expr) => {
        match $self {
            AnyModel::Lstm($m) => $body,
            AnyModel::Gru($m) => $body,
            AnyModel::Nnarx($m) => $body,
            AnyModel::Esn($m) => $body,
        }
    };
}

impl AnyModel {
    /// A randomly initialised model (see each family's `new` for the scheme).
    ///
    /// # Errors
    /// [`ModelError::InvalidConfig`] for zero or out-of-range sizes.
    pub fn new(
        config: ModelConfig,
        n_inputs: usize,
        n_outputs: usize,
        seed: u64,
    ) -> Result<Self, ModelError> {
        Ok(match config {
            ModelConfig::Lstm(c) => Self::Lstm(Lstm::new(c, n_inputs, n_outputs, seed)?),
            ModelConfig::Gru(c) => Self::Gru(Gru::new(c, n_inputs, n_outputs, seed)?),
            ModelConfig::Nnarx(c) => Self::Nnarx(Nnarx::new(c, n_inputs, n_outputs, seed)?),
            ModelConfig::Esn(c) => Self::Esn(Esn::new(c, n_inputs, n_outputs, seed)?),
        })
    }

    /// The family and size configuration.
    pub fn config(&self) -> ModelConfig {
        match self {
            Self::Lstm(m) => ModelConfig::Lstm(*m.config()),
            Self::Gru(m) => ModelConfig::Gru(*m.config()),
            Self::Nnarx(m) => ModelConfig::Nnarx(m.config().clone()),
            Self::Esn(m) => ModelConfig::Esn(*m.config()),
        }
    }

    /// The NNARX inside, if that is the family (for `state_from_history`).
    pub fn as_nnarx(&self) -> Option<&Nnarx> {
        match self {
            Self::Nnarx(m) => Some(m),
            _ => None,
        }
    }

    /// Where Θ holds the recurrent matrices U of a gated family (the LSTM's and GRU's
    /// hidden-to-gate weights), one range per gate; `None` for the other families. What is left
    /// are the weights on the inputs, the biases and the readout: the part of the model that
    /// carries a change of how the inputs act and of what the state means for the outputs.
    pub fn recurrent_ranges(&self) -> Option<Vec<std::ops::Range<usize>>> {
        use super::gated::GatedLayout;
        fn ranges<M: GatedLayout>(model: &M) -> Vec<std::ops::Range<usize>> {
            let [_, hidden, _] = model.sizes();
            (0..M::GATES).map(|gate| model.u(gate)..model.u(gate) + hidden * hidden).collect()
        }
        match self {
            Self::Lstm(m) => Some(ranges(m)),
            Self::Gru(m) => Some(ranges(m)),
            _ => None,
        }
    }

    /// The directions in Θ of an affine correction of the inputs and outputs, at the current
    /// weights of a gated family (`None` for the others): the model on `a ⊙ u + b` with its
    /// outputs taken `c ⊙ y + d` is Θ + Σ_k z_k P_k with z = (a − 1, b, c − 1, d), exactly,
    /// since the inputs enter only through the gates' W and the outputs only through the
    /// readout. In that order: per input its scale and its shift, then per output its scale
    /// and its shift. A drift that changes how strongly an input acts (a pump that wears) is
    /// one such correction at every operating point.
    pub fn affine_directions(&self) -> Option<Vec<Vec<f64>>> {
        use super::gated::GatedLayout;
        fn directions<M: GatedLayout>(model: &M, theta: &[f64]) -> Vec<Vec<f64>> {
            let [nu, nh, ny] = model.sizes();
            let mut all = Vec::with_capacity(2 * (nu + ny));
            for j in 0..nu {
                let (mut scale, mut shift) = (vec![0.0; theta.len()], vec![0.0; theta.len()]);
                for gate in 0..M::GATES {
                    for row in 0..nh {
                        let w = model.w(gate) + row * nu + j;
                        scale[w] = theta[w];
                        shift[model.b(gate) + row] = theta[w];
                    }
                }
                all.extend([scale, shift]);
            }
            for i in 0..ny {
                let (mut scale, mut shift) = (vec![0.0; theta.len()], vec![0.0; theta.len()]);
                for column in 0..nh {
                    let u = model.uy() + i * nh + column;
                    scale[u] = theta[u];
                }
                scale[model.by() + i] = theta[model.by() + i];
                shift[model.by() + i] = 1.0;
                all.extend([scale, shift]);
            }
            all
        }
        match self {
            Self::Lstm(m) => Some(directions(m, self.params())),
            Self::Gru(m) => Some(directions(m, self.params())),
            _ => None,
        }
    }

    /// The ESN inside, if that is the family (for the ridge readout fit).
    pub fn as_esn_mut(&mut self) -> Option<&mut Esn> {
        match self {
            Self::Esn(m) => Some(m),
            _ => None,
        }
    }

    /// Serialises to the JSON form.
    ///
    /// # Errors
    /// [`ModelError::InvalidFormat`] if serialisation fails (it cannot for
    /// finite parameters, which every model holds).
    pub fn to_json(&self) -> Result<String, ModelError> {
        serde_json::to_string(self).map_err(|e| ModelError::InvalidFormat(e.to_string()))
    }

    /// Parses and validates the JSON form.
    ///
    /// # Errors
    /// [`ModelError::InvalidFormat`] for malformed or inconsistent data.
    pub fn from_json(text: &str) -> Result<Self, ModelError> {
        serde_json::from_str(text).map_err(|e| ModelError::InvalidFormat(e.to_string()))
    }
}

impl TryFrom<SerializedModel> for AnyModel {
    type Error = ModelError;

    fn try_from(s: SerializedModel) -> Result<Self, ModelError> {
        let (nu, ny) = (s.n_inputs, s.n_outputs);
        let family = s.config.family();
        match (s.config, s.fixed) {
            (ModelConfig::Esn(c), Some(reservoir)) => {
                Ok(Self::Esn(Esn::from_parts(c, nu, ny, reservoir, &s.theta)?))
            }
            (ModelConfig::Esn(_), None) => {
                Err(ModelError::InvalidFormat("esn model without its fixed reservoir".into()))
            }
            (_, Some(_)) => {
                Err(ModelError::InvalidFormat(format!("{family} model must not carry fixed data")))
            }
            (ModelConfig::Lstm(c), None) => Ok(Self::Lstm(Lstm::from_params(c, nu, ny, &s.theta)?)),
            (ModelConfig::Gru(c), None) => Ok(Self::Gru(Gru::from_params(c, nu, ny, &s.theta)?)),
            (ModelConfig::Nnarx(c), None) => Ok(Self::Nnarx(Nnarx::from_params(c, nu, ny, &s.theta)?)),
        }
    }
}

impl From<AnyModel> for SerializedModel {
    fn from(model: AnyModel) -> Self {
        let fixed = match &model {
            AnyModel::Esn(m) => Some(m.reservoir().clone()),
            _ => None,
        };
        Self {
            config: model.config(),
            n_inputs: model.n_inputs(),
            n_outputs: model.n_outputs(),
            theta: model.params().to_vec(),
            fixed,
        }
    }
}

impl From<Lstm> for AnyModel {
    fn from(m: Lstm) -> Self {
        Self::Lstm(m)
    }
}
impl From<Gru> for AnyModel {
    fn from(m: Gru) -> Self {
        Self::Gru(m)
    }
}
impl From<Nnarx> for AnyModel {
    fn from(m: Nnarx) -> Self {
        Self::Nnarx(m)
    }
}
impl From<Esn> for AnyModel {
    fn from(m: Esn) -> Self {
        Self::Esn(m)
    }
}

/// Every method comes from the family inside, through its equations.
impl RecurrentModel for AnyModel {
    fn equations(&self) -> &dyn StepAdjoint {
        dispatch!(self, m => m)
    }
    fn equations_mut(&mut self) -> &mut dyn StepAdjoint {
        dispatch!(self, m => m)
    }
}
