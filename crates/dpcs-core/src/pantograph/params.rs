//! Lumped-mass pantograph parameters and presets.
//!
//! A pantograph is a vertical chain of stages, head first:
//!
//! ```text
//!   contact force Fpc (down) ─> [stage 0: head m1] ─ k1,c1 ─ [stage 1: m2] ─ k2,c2 ─ [stage 2: m3] ─ k3,c3 ─ roof
//! ```
//!
//! Stage `i`'s spring and damper connect it to stage `i + 1`; the last stage's connect it to the car
//! roof. The static lift and the actuator force act upwards on the last stage; the aerodynamic
//! uplift acts upwards on [`PantographParams::aero_stage`]. Two- and three-stage chains are the
//! usual models; any length ≥ 1 is accepted.

use serde::{Deserialize, Serialize};

use crate::error::{require_finite, require_non_negative, require_positive, ConfigError};

/// One lumped stage of the chain.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Stage {
    /// Mass \[kg\]; > 0.
    pub mass: f64,
    /// Stiffness to the stage below (or the roof for the last stage) [N/m]; ≥ 0.
    pub stiffness: f64,
    /// Viscous damping to the stage below (or the roof) [N·s/m]; ≥ 0.
    pub damping: f64,
}

/// Aerodynamic uplift `F = a v² + b v + c` with `v` in km/h (the form published for the DSA380).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AeroUplift {
    /// Quadratic coefficient [N/(km/h)²].
    pub a: f64,
    /// Linear coefficient [N/(km/h)].
    pub b: f64,
    /// Constant term \[N\].
    pub c: f64,
}

impl AeroUplift {
    /// No aerodynamic uplift.
    pub const NONE: Self = Self {
        a: 0.0,
        b: 0.0,
        c: 0.0,
    };

    /// Uplift force \[N\] at `speed_kmh` [km/h] (the only place km/h enters: the published fit uses it).
    pub fn force(&self, speed_kmh: f64) -> f64 {
        self.a * speed_kmh * speed_kmh + self.b * speed_kmh + self.c
    }
}

/// A lumped-mass pantograph.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PantographParams {
    /// Preset or user name, for reports.
    pub name: String,
    /// Stages, head first; at least one.
    pub stages: Vec<Stage>,
    /// Static lift force on the last stage \[N\], upwards; ≥ 0.
    pub static_lift: f64,
    /// Aerodynamic uplift law.
    pub aero: AeroUplift,
    /// Index of the stage the aerodynamic uplift acts on; < `stages.len()`.
    pub aero_stage: usize,
}

impl PantographParams {
    /// SSS400+ (reconstructed, tag \[X\]): collector stage m1 = 6.0 kg, k1 = 10 000 N/m, c1 = 10 N·s/m,
    /// centred on the seed paper's robustness examples (m1 5.80/6.25 kg, c1 9.81/10.27 N·s/m,
    /// k1 10 368/9 898 N/m); frame stages m2 = 6.0 kg, k2 = 14 100 N/m, c2 = 0, m3 = 5.8 kg,
    /// k3 = 0.1 N/m, c3 = 70 N·s/m from the DSA380 \[C\]; static lift 70 N; DSA380 aerodynamic
    /// uplift on m2 \[C\]. The real SSS400+ table is not available.
    pub fn sss400plus() -> Self {
        Self {
            name: "sss400plus".into(),
            stages: vec![
                Stage {
                    mass: 6.0,
                    stiffness: 10_000.0,
                    damping: 10.0,
                },
                Stage {
                    mass: 6.0,
                    stiffness: 14_100.0,
                    damping: 0.0,
                },
                Stage {
                    mass: 5.8,
                    stiffness: 0.1,
                    damping: 70.0,
                },
            ],
            static_lift: 70.0,
            aero: Self::DSA380_AERO,
            aero_stage: 1,
        }
    }

    /// DSA380 (confirmed, tag \[C\]: Wang, Liu et al., SWJTU, EMTP pantograph-arcing paper, Table II):
    /// 7.12 / 6.0 / 5.8 kg, 9 430 / 14 100 / 0.1 N/m, 0 / 0 / 70 N·s/m, static lift 70 N,
    /// aerodynamic uplift 0.00095 v² + 0.0017 v − 0.2 N (v in km/h) on m2.
    pub fn dsa380() -> Self {
        Self {
            name: "dsa380".into(),
            stages: vec![
                Stage {
                    mass: 7.12,
                    stiffness: 9430.0,
                    damping: 0.0,
                },
                Stage {
                    mass: 6.0,
                    stiffness: 14_100.0,
                    damping: 0.0,
                },
                Stage {
                    mass: 5.8,
                    stiffness: 0.1,
                    damping: 70.0,
                },
            ],
            static_lift: 70.0,
            aero: Self::DSA380_AERO,
            aero_stage: 1,
        }
    }

    /// EN 50318:2002 reference pantograph, two-mass (reproduced, tag \[R\]): head 7.2 kg, frame 15 kg,
    /// k1 = 4 200 N/m, k2 = 50 N/m, c1 = 10 N·s/m, c2 = 90 N·s/m. Its static force is not confirmed
    /// (tag \[M\]: about 120 N); no aerodynamic term (the reference case specifies a constant force).
    pub fn en50318() -> Self {
        Self {
            name: "en50318".into(),
            stages: vec![
                Stage {
                    mass: 7.2,
                    stiffness: 4200.0,
                    damping: 10.0,
                },
                Stage {
                    mass: 15.0,
                    stiffness: 50.0,
                    damping: 90.0,
                },
            ],
            static_lift: 120.0,
            aero: AeroUplift::NONE,
            aero_stage: 1,
        }
    }

    /// DSA380 aerodynamic uplift fit \[C\].
    pub const DSA380_AERO: AeroUplift = AeroUplift {
        a: 0.00095,
        b: 0.0017,
        c: -0.2,
    };

    /// Checks every field; `path` prefixes the field names in errors (e.g. `pantographs[1]`).
    pub fn validate(&self, path: &str) -> Result<(), ConfigError> {
        if self.stages.is_empty() {
            return Err(ConfigError::invalid(
                format!("{path}.stages"),
                "a pantograph needs at least one stage",
            ));
        }
        for (i, s) in self.stages.iter().enumerate() {
            require_positive(&format!("{path}.stages[{i}].mass"), s.mass)?;
            require_non_negative(&format!("{path}.stages[{i}].stiffness"), s.stiffness)?;
            require_non_negative(&format!("{path}.stages[{i}].damping"), s.damping)?;
        }
        require_non_negative(&format!("{path}.static_lift"), self.static_lift)?;
        require_finite(&format!("{path}.aero.a"), self.aero.a)?;
        require_finite(&format!("{path}.aero.b"), self.aero.b)?;
        require_finite(&format!("{path}.aero.c"), self.aero.c)?;
        if self.aero_stage >= self.stages.len() {
            return Err(ConfigError::out_of_range(
                format!("{path}.aero_stage"),
                self.aero_stage as f64,
                format!("< {} (number of stages)", self.stages.len()),
            ));
        }
        Ok(())
    }

    /// Number of stages (masses).
    pub fn n_stages(&self) -> usize {
        self.stages.len()
    }
}

impl Default for PantographParams {
    fn default() -> Self {
        Self::sss400plus()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_validate() {
        for p in [
            PantographParams::sss400plus(),
            PantographParams::dsa380(),
            PantographParams::en50318(),
        ] {
            p.validate("pantograph").expect("preset is valid");
        }
    }

    #[test]
    fn negative_mass_names_the_field() {
        let mut p = PantographParams::sss400plus();
        p.stages[0].mass = -1.0;
        let e = p.validate("pantographs[0]").unwrap_err();
        assert!(
            matches!(e, ConfigError::OutOfRange { ref field, .. } if field == "pantographs[0].stages[0].mass")
        );
    }

    #[test]
    fn aero_uplift_matches_published_fit() {
        // 0.00095·300² + 0.0017·300 − 0.2 = 85.5 + 0.51 − 0.2
        let f = PantographParams::DSA380_AERO.force(300.0);
        assert!((f - 85.81).abs() < 1e-12);
    }
}
