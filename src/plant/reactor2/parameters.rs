//! The physical parameters of reactor 2 (Table I of the paper) and their names.
//!
//! Every value is taken literally from the table, signs included: `EA_R = -100` makes the
//! Arrhenius factor `exp(-EA_R / T2)` grow with 1/T2, and negative reaction enthalpies make the
//! reactions exothermic in the energy balance of eq. (7).

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// Values of every Table I parameter. Field names follow the table.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Parameters {
    /// Liquid density ρ [kg/m³].
    pub rho: f64,
    /// Cross-section of reactor 2, A2 (m).
    #[serde(rename = "A2")]
    pub a2: f64,
    /// Outflow coefficient of reactor 1, kv1 [kg/(m s)]: F1 = kv1 H1.
    pub kv1: f64,
    /// Outflow coefficient of reactor 2, kv2 [kg/(m s)]: F2 = kv2 H2.
    pub kv2: f64,
    /// Concentration of A in the fresh feed, xA0 [wt%].
    #[serde(rename = "xA0")]
    pub xa0: f64,
    /// Pre-exponential factor of reaction A -> B, kA [1/s]. The paper's drifting parameter.
    #[serde(rename = "kA")]
    pub ka: f64,
    /// Pre-exponential factor of reaction B -> C, kB [1/s].
    #[serde(rename = "kB")]
    pub kb: f64,
    /// Activation energy over the gas constant of reaction A, EA/R (K) (Table I: -100).
    #[serde(rename = "EA_R")]
    pub ea_r: f64,
    /// Activation energy over the gas constant of reaction B, EB/R (K) (Table I: -150).
    #[serde(rename = "EB_R")]
    pub eb_r: f64,
    /// Reaction enthalpy of A -> B, ΔH_A [kJ/kg].
    #[serde(rename = "dHA")]
    pub dha: f64,
    /// Reaction enthalpy of B -> C, ΔH_B [kJ/kg].
    #[serde(rename = "dHB")]
    pub dhb: f64,
    /// Heat capacity Cp [kJ/(kg K)].
    #[serde(rename = "Cp")]
    pub cp: f64,
    /// Temperature of the fresh feed, T0 (K).
    #[serde(rename = "T0")]
    pub t0: f64,
}

impl Parameters {
    /// The nominal plant of Table I.
    pub const NOMINAL: Parameters = Parameters {
        rho: 0.15,
        a2: 3.0,
        kv1: 0.5,
        kv2: 0.5,
        xa0: 1.0,
        ka: 0.336,
        kb: 0.089,
        ea_r: -100.0,
        eb_r: -150.0,
        dha: -40.0,
        dhb: -50.0,
        cp: 2.5,
        t0: 313.0,
    };

    /// The value of one parameter.
    pub fn get(&self, name: ParameterName) -> f64 {
        *self.slot(name)
    }

    /// Sets one parameter.
    pub fn set(&mut self, name: ParameterName, value: f64) {
        *self.slot_mut(name) = value;
    }

    fn slot(&self, name: ParameterName) -> &f64 {
        match name {
            ParameterName::Rho => &self.rho,
            ParameterName::A2 => &self.a2,
            ParameterName::Kv1 => &self.kv1,
            ParameterName::Kv2 => &self.kv2,
            ParameterName::XA0 => &self.xa0,
            ParameterName::KA => &self.ka,
            ParameterName::KB => &self.kb,
            ParameterName::EaR => &self.ea_r,
            ParameterName::EbR => &self.eb_r,
            ParameterName::DHA => &self.dha,
            ParameterName::DHB => &self.dhb,
            ParameterName::Cp => &self.cp,
            ParameterName::T0 => &self.t0,
        }
    }

    fn slot_mut(&mut self, name: ParameterName) -> &mut f64 {
        match name {
            ParameterName::Rho => &mut self.rho,
            ParameterName::A2 => &mut self.a2,
            ParameterName::Kv1 => &mut self.kv1,
            ParameterName::Kv2 => &mut self.kv2,
            ParameterName::XA0 => &mut self.xa0,
            ParameterName::KA => &mut self.ka,
            ParameterName::KB => &mut self.kb,
            ParameterName::EaR => &mut self.ea_r,
            ParameterName::EbR => &mut self.eb_r,
            ParameterName::DHA => &mut self.dha,
            ParameterName::DHB => &mut self.dhb,
            ParameterName::Cp => &mut self.cp,
            ParameterName::T0 => &mut self.t0,
        }
    }
}

impl Default for Parameters {
    fn default() -> Self {
        Self::NOMINAL
    }
}

impl crate::plant::NamedParameters for Parameters {
    fn get_named(&self, name: &str) -> Option<f64> {
        name.parse().ok().map(|p| self.get(p))
    }

    fn set_named(&mut self, name: &str, value: f64) -> bool {
        name.parse().map(|p| self.set(p, value)).is_ok()
    }
}

/// The name of a Table I parameter, spelled as in drift files and messages.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize, JsonSchema)]
pub enum ParameterName {
    /// ρ
    #[serde(rename = "rho")]
    Rho,
    /// A2
    #[serde(rename = "A2")]
    A2,
    /// kv1
    #[serde(rename = "kv1")]
    Kv1,
    /// kv2
    #[serde(rename = "kv2")]
    Kv2,
    /// xA0
    #[serde(rename = "xA0")]
    XA0,
    /// kA
    #[serde(rename = "kA")]
    KA,
    /// kB
    #[serde(rename = "kB")]
    KB,
    /// EA/R
    #[serde(rename = "EA_R")]
    EaR,
    /// EB/R
    #[serde(rename = "EB_R")]
    EbR,
    /// ΔH_A
    #[serde(rename = "dHA")]
    DHA,
    /// ΔH_B
    #[serde(rename = "dHB")]
    DHB,
    /// Cp
    #[serde(rename = "Cp")]
    Cp,
    /// T0
    #[serde(rename = "T0")]
    T0,
}

impl ParameterName {
    /// Every parameter, in Table I order.
    pub const ALL: [ParameterName; 13] = [
        ParameterName::Rho,
        ParameterName::A2,
        ParameterName::Kv1,
        ParameterName::Kv2,
        ParameterName::XA0,
        ParameterName::KA,
        ParameterName::KB,
        ParameterName::EaR,
        ParameterName::EbR,
        ParameterName::DHA,
        ParameterName::DHB,
        ParameterName::Cp,
        ParameterName::T0,
    ];

    /// The spelling used in files and messages.
    pub fn as_str(self) -> &'static str {
        match self {
            ParameterName::Rho => "rho",
            ParameterName::A2 => "A2",
            ParameterName::Kv1 => "kv1",
            ParameterName::Kv2 => "kv2",
            ParameterName::XA0 => "xA0",
            ParameterName::KA => "kA",
            ParameterName::KB => "kB",
            ParameterName::EaR => "EA_R",
            ParameterName::EbR => "EB_R",
            ParameterName::DHA => "dHA",
            ParameterName::DHB => "dHB",
            ParameterName::Cp => "Cp",
            ParameterName::T0 => "T0",
        }
    }
}

impl fmt::Display for ParameterName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A parameter name that is not in Table I.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "unknown plant parameter '{0}' (known: rho, A2, kv1, kv2, xA0, kA, kB, EA_R, EB_R, dHA, dHB, Cp, T0)"
)]
pub struct UnknownParameter(pub String);

impl FromStr for ParameterName {
    type Err = UnknownParameter;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        ParameterName::ALL
            .into_iter()
            .find(|p| p.as_str() == s)
            .ok_or_else(|| UnknownParameter(s.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_reach_their_own_field() {
        let mut p = Parameters::NOMINAL;
        for (i, name) in ParameterName::ALL.into_iter().enumerate() {
            assert_eq!(name.as_str().parse::<ParameterName>(), Ok(name));
            p.set(name, 1000.0 + i as f64);
        }
        for (i, name) in ParameterName::ALL.into_iter().enumerate() {
            assert_eq!(p.get(name), 1000.0 + i as f64);
        }
        assert!("ka".parse::<ParameterName>().is_err());
    }

    #[test]
    fn serde_names_match_display_names() {
        let json = serde_json::to_value(Parameters::NOMINAL).unwrap();
        for name in ParameterName::ALL {
            assert_eq!(json[name.as_str()], Parameters::NOMINAL.get(name));
        }
    }
}
