//! Catenary presets with their provenance, tagged per value:
//! [C] confirmed in a published table, [R] reproduced by third parties, [M] typical value recalled
//! from the literature (not confirmed), [D] derived, [X] reconstructed for this project.

use super::params::{
    CatenaryParams, DropperParams, DropperStiffness, MeshParams, RayleighParams, SteadyArmParams,
    StitchParams, WireParams,
};

/// `n` equally spaced dropper positions from `first` to `last` [m].
fn evenly_spaced(first: f64, last: f64, n: usize) -> Vec<f64> {
    let step = (last - first) / (n - 1) as f64;
    (0..n).map(|k| first + k as f64 * step).collect()
}

/// Contact wire CTMH150: 1.35 kg/m, EI 195 N·m² [M]; EA 1.8e7 N [D] (150 mm² × 120 GPa).
fn ctmh150(tension: f64) -> WireParams {
    WireParams {
        density: 1.35,
        tension,
        ea: 1.8e7,
        ei: 195.0,
    }
}

/// Messenger JTMH120: EI 131.7 N·m² [M]; EA 1.2e7 N [M].
fn jtmh120(density: f64, tension: f64) -> WireParams {
    WireParams {
        density,
        tension,
        ea: 1.2e7,
        ei: 131.7,
    }
}

/// Steady arm of §2: 1.0 kg at the contact wire, no vertical spring [M].
const STEADY_ARM_1KG: SteadyArmParams = SteadyArmParams {
    mass: 1.0,
    stiffness: None,
};

/// Rayleigh damping α = 0.0125 s⁻¹, β = 1.0e-4 s [M].
const RAYLEIGH: RayleighParams = RayleighParams {
    alpha: 0.0125,
    beta: 1.0e-4,
};

/// Contact-wire design height 5.3 m [X]: a datum only, no table gives it and the dynamics do not
/// depend on it.
const CONTACT_HEIGHT: f64 = 5.3;

impl CatenaryParams {
    /// Wuhan–Guangzhou high-speed line, stitched catenary for 350 km/h (mostly typical values, tag
    /// \[M\]: the line's own table is not available). 20 spans of 50 m [C seed: pantograph interval
    /// 150 m = three spans; ≥ 20 spans modelled]; encumbrance 1.6 m [M, 1.4–1.6 m recommended C];
    /// contact wire CTMH150 1.35 kg/m at 30 kN, EI 195 N·m² \[M\], EA 1.8e7 N \[D\]; messenger JTMH120
    /// 1.07 kg/m at 21 kN, EI 131.7 N·m², EA 1.2e7 N \[M\]; stitch wire JTMH35 0.31 kg/m at 3.5 kN,
    /// 18 m (±9 m), EA 3.5e6 N \[M\], EI 11 N·m² \[D\]; 7 droppers per span evenly from 4.5 m to
    /// 45.5 m [X; first ≈ 4.5 m C], the first and last on the stitch wire; droppers 0.14 kg/m [C,
    /// SWJTU Beijing–Yizhuang], 1e5 N/m when taut [M, EN 50318 convention]; clamps 0.195 kg
    /// (messenger) / 0.165 kg (contact) \[R\]; steady arm 1.0 kg, no spring \[M\]; messenger fixed at
    /// the supports \[M\]; no pre-sag [C recommendation]; Rayleigh α = 0.0125 s⁻¹, β = 1e-4 s \[M\];
    /// design height 5.3 m [X, datum only]; elements ≤ 0.5 m.
    pub fn wuhan_guangzhou() -> Self {
        Self {
            name: "wuhan_guangzhou".into(),
            span_length: 50.0,
            n_spans: 20,
            span_lengths: None,
            encumbrance: 1.6,
            contact_height: CONTACT_HEIGHT,
            presag: 0.0,
            contact_wire: ctmh150(30_000.0),
            messenger_wire: jtmh120(1.07, 21_000.0),
            stitch_wire: Some(StitchParams {
                wire: WireParams {
                    density: 0.31,
                    tension: 3_500.0,
                    ea: 3.5e6,
                    ei: 11.0,
                },
                length: 18.0,
            }),
            droppers: DropperParams {
                positions: evenly_spaced(4.5, 45.5, 7),
                density: 0.14,
                stiffness: DropperStiffness::Spring(1.0e5),
                clamp_mass_upper: 0.195,
                clamp_mass_lower: 0.165,
            },
            steady_arm: STEADY_ARM_1KG,
            messenger_support_stiffness: None,
            rayleigh: RAYLEIGH,
            mesh: MeshParams::default(),
            height_errors: None,
            span_droppers: None,
            height_offsets: None,
        }
    }

    /// EN 50318:2002 reference catenary (inputs recalled, not confirmed: tag \[M\] throughout). 10
    /// spans of 60 m; contact wire 1.35 kg/m at 20 kN, EI 195 N·m²; messenger 1.07 kg/m at 16 kN,
    /// EI 131.7 N·m²; wire EA as the Wuhan–Guangzhou set (not given by the reference) \[M\];
    /// encumbrance 1.2 m; no pre-sag; no stitch wire; 9 droppers per span evenly from 4.5 m to
    /// 55.5 m, 1e5 N/m when taut, 0.14 kg/m; clamps 0.195 / 0.165 kg \[R\], steady arm 1.0 kg without
    /// spring, messenger fixed at the supports and Rayleigh α = 0.0125 s⁻¹, β = 1e-4 s as §2 of
    /// the parameter file; design height 5.3 m [X, datum only]. The EN 50318 acceptance ranges
    /// make a match plausibility, not proof.
    pub fn en50318_2002() -> Self {
        Self {
            name: "en50318_2002".into(),
            span_length: 60.0,
            n_spans: 10,
            span_lengths: None,
            encumbrance: 1.2,
            contact_height: CONTACT_HEIGHT,
            presag: 0.0,
            contact_wire: ctmh150(20_000.0),
            messenger_wire: jtmh120(1.07, 16_000.0),
            stitch_wire: None,
            droppers: DropperParams {
                positions: evenly_spaced(4.5, 55.5, 9),
                density: 0.14,
                stiffness: DropperStiffness::Spring(1.0e5),
                clamp_mass_upper: 0.195,
                clamp_mass_lower: 0.165,
            },
            steady_arm: STEADY_ARM_1KG,
            messenger_support_stiffness: None,
            rayleigh: RAYLEIGH,
            mesh: MeshParams::default(),
            height_errors: None,
            span_droppers: None,
            height_offsets: None,
        }
    }

    /// Benchmark-style catenary after the 2015 pantograph–catenary interaction benchmark (tag \[R\]
    /// where the parameter file reproduces it, recalled). Span 55 m, encumbrance 1.2 m, 9 droppers
    /// at 4.5, 10.25, …, 50.5 m, pre-sag 55 mm at mid-span, contact wire 1.35 kg/m at 22 kN, EI
    /// 195 N·m², messenger 1.08 kg/m at 16 kN, EI 131.7 N·m², droppers 0.117 kg/m with EA 200 kN,
    /// clamps 0.195 / 0.165 kg, steady-arm spring 2673.58 N/m, messenger support spring 5e5 N/m
    /// \[R\]. Not in that set and taken from §2 of the parameter file \[M\]: 10 spans, wire EA, steady
    /// arm mass 1.0 kg, Rayleigh α = 0.0125 s⁻¹, β = 1e-4 s; design height 5.3 m [X, datum only].
    pub fn benchmark_55m() -> Self {
        Self {
            name: "benchmark_55m".into(),
            span_length: 55.0,
            n_spans: 10,
            span_lengths: None,
            encumbrance: 1.2,
            contact_height: CONTACT_HEIGHT,
            presag: 0.055,
            contact_wire: ctmh150(22_000.0),
            messenger_wire: jtmh120(1.08, 16_000.0),
            stitch_wire: None,
            droppers: DropperParams {
                positions: evenly_spaced(4.5, 50.5, 9),
                density: 0.117,
                stiffness: DropperStiffness::Axial(2.0e5),
                clamp_mass_upper: 0.195,
                clamp_mass_lower: 0.165,
            },
            steady_arm: SteadyArmParams {
                mass: 1.0,
                stiffness: Some(2673.58),
            },
            messenger_support_stiffness: Some(5.0e5),
            rayleigh: RAYLEIGH,
            mesh: MeshParams::default(),
            height_errors: None,
            span_droppers: None,
            height_offsets: None,
        }
    }
}

impl Default for CatenaryParams {
    fn default() -> Self {
        Self::wuhan_guangzhou()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_validate() {
        for p in [
            CatenaryParams::wuhan_guangzhou(),
            CatenaryParams::en50318_2002(),
            CatenaryParams::benchmark_55m(),
        ] {
            p.validate().expect("preset is valid");
        }
    }

    #[test]
    fn dropper_positions_match_the_published_lists() {
        let wg = CatenaryParams::wuhan_guangzhou().droppers.positions;
        let listed = [4.5, 11.33, 18.17, 25.0, 31.83, 38.67, 45.5];
        for (a, b) in wg.iter().zip(listed) {
            assert!((a - b).abs() < 0.005, "{a} vs {b}");
        }
        let bm = CatenaryParams::benchmark_55m().droppers.positions;
        let listed = [4.5, 10.25, 16.0, 21.75, 27.5, 33.25, 39.0, 44.75, 50.5];
        for (a, b) in bm.iter().zip(listed) {
            assert!((a - b).abs() < 1e-12, "{a} vs {b}");
        }
    }

    #[test]
    fn params_round_trip_through_json() {
        let p = CatenaryParams::benchmark_55m();
        let s = serde_json::to_string(&p).expect("serialise");
        let q: CatenaryParams = serde_json::from_str(&s).expect("deserialise");
        assert_eq!(p, q);
        let bad = s.replacen("\"presag\"", "\"pre_sag\"", 1);
        assert!(serde_json::from_str::<CatenaryParams>(&bad).is_err());
    }
}
