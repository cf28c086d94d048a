//! Unit conversions between the thesis's mixed technical units
//! (kgf, cm, kgf/cm²) and the SI units used everywhere in this crate.
//!
//! **The crate's unit system is SI**: m, kg, s, N, Pa, m³, rad. Spool
//! displacement is in metres, pressures in pascals.

/// Standard gravity \[m/s²\] (one kilogram-force is this many newtons).
pub const STANDARD_GRAVITY: f64 = 9.806_65;
/// One kgf/cm² in pascals.
pub const KGF_PER_CM2: f64 = STANDARD_GRAVITY * 1.0e4;
/// One centimetre in metres.
pub const CM: f64 = 0.01;
/// One cm³ in m³.
pub const CM3: f64 = 1.0e-6;

/// Converts kgf/cm² to Pa.
pub fn kgf_cm2_to_pa(p: f64) -> f64 {
    p * KGF_PER_CM2
}

/// Converts Pa to kgf/cm².
pub fn pa_to_kgf_cm2(p: f64) -> f64 {
    p / KGF_PER_CM2
}
