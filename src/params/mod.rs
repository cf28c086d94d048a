//! **The parameter registry**: every tunable parameter declared once — its
//! `--set` key, FMU variable name, unit, range, description and accessor —
//! in one table per configuration it lives in:
//!
//! - [`controller::CONTROLLER`]: the adaptive GPC controller and MOD
//!   ([`Tuning`]): `estimator.*`, `gpc.*`, `mod.*` and `GpcMod.fmu`'s
//!   parameters;
//! - [`plant::FLEXIBLE_LINK`] and [`plant::HYDRAULIC_ARM`]: the plants'
//!   `plant.*` keys and `FlexibleLink.fmu`'s / `HydraulicArm.fmu`'s
//!   parameters;
//! - [`run::LOOP`] and [`run::RUN`]: what only a simulated run has —
//!   setpoints, the estimator's start, noise, duration, exchange order.
//!
//! Defaults are not repeated here: a parameter's default is what its
//! accessor reads from the configuration's `Default` (and, for MOD, the
//! presets). Everything else that names a parameter reads these tables:
//! [`set`] (the command line's `--set KEY=VALUE`), [`keys`] (its help),
//! the FMU variable tables (and so `modelDescription.xml`, with the range
//! checks of `fmi2Set*`), and [`markdown`] (`docs/parameters.md`, checked
//! current by a test).
//!
//! Adding a tunable to the controller is one entry in
//! [`controller::CONTROLLER`] plus the code that uses it
//! (`docs/architecture.md` walks through an example).
//!
//! ```
//! use gpcmod::params::{self, controller::CONTROLLER};
//! let mut s = gpcmod::sim::scenario::find("fig6.4-B")?.config;
//! params::set(&mut s, "mod.k_wait", "5")?;
//! assert_eq!(s.loops[0].mod_config.unwrap().k_wait, 5);
//! let k_wait = CONTROLLER.iter().find(|p| p.key == Some("mod.k_wait")).unwrap();
//! assert_eq!(k_wait.fmu.unwrap().name, "kWait");
//! assert!(params::set(&mut s, "mod.k_wait", "0").is_err()); // below its range
//! # Ok::<(), gpcmod::Error>(())
//! ```

// The accessor macros take the target type, by default the `Target` alias
// of the table module: a builder chain hides the element type from inference.

/// `Param::new` for a real field at the path given (of `T;`, else of the module's `Target`).
macro_rules! real {
    ($t:ty; $($f:ident).+) => {
        $crate::params::Param::<$t>::new($crate::params::Kind::Real, |t| t.$($f).+, |t, v| t.$($f).+ = v)
    };
    ($($f:ident).+) => { real!(Target; $($f).+) };
}
/// `Param::new` for a `usize` field.
macro_rules! count {
    ($t:ty; $($f:ident).+) => {
        $crate::params::Param::<$t>::new(
            $crate::params::Kind::Count,
            |t| t.$($f).+ as f64,
            |t, v| t.$($f).+ = v as usize,
        )
    };
    ($($f:ident).+) => { count!(Target; $($f).+) };
}
/// `Param::new` for a `bool` field.
macro_rules! flag {
    ($t:ty; $($f:ident).+) => {
        $crate::params::Param::<$t>::new(
            $crate::params::Kind::Flag,
            |t| t.$($f).+ as i32 as f64,
            |t, v| t.$($f).+ = v != 0.0,
        )
    };
    ($($f:ident).+) => { flag!(Target; $($f).+) };
}

pub mod controller;
pub mod plant;
pub mod run;

pub use controller::Tuning;
pub use run::set;

use crate::error::{Error, Result};

/// What values a parameter takes, and how they are written.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Kind {
    /// A real number (FMI Real).
    Real,
    /// A whole number ≥ 0 (FMI Integer).
    Count,
    /// true / false (FMI Boolean); also 1/0, on/off, yes/no on the command line.
    Flag,
    /// One of the named items, held as its number 1, 2, … (FMI Integer).
    Choice(&'static [&'static str]),
    /// Applies one of the named settings to the configuration; not a
    /// stored value, so it has no default.
    Preset(&'static [&'static str]),
}

/// The values a parameter accepts: `min ≤ v ≤ max` (`min < v` if
/// `min_open`, `v < max` if `max_open`); ±∞ only where `infinite` allows it
/// (an inactive limit), and then beside the finite values of the bounds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Range {
    /// Lower bound, −∞ for none.
    pub min: f64,
    /// Upper bound, +∞ for none.
    pub max: f64,
    /// The lower bound itself is excluded.
    pub min_open: bool,
    /// The upper bound itself is excluded.
    pub max_open: bool,
    /// ±∞ is a legal value.
    pub infinite: bool,
}

impl Range {
    /// Any finite number.
    pub const ANY: Range = Range::new(f64::NEG_INFINITY, f64::INFINITY);
    /// Finite and ≥ 0.
    pub const NON_NEGATIVE: Range = Range::new(0.0, f64::INFINITY);
    /// Finite and > 0.
    pub const POSITIVE: Range = Range::NON_NEGATIVE.open();
    /// A fraction in [0, 1].
    pub const FRACTION: Range = Range::new(0.0, 1.0);

    /// `[min, max]`, finite values only.
    pub const fn new(min: f64, max: f64) -> Self {
        Range {
            min,
            max,
            min_open: false,
            max_open: false,
            infinite: false,
        }
    }

    /// The same range without its lower bound.
    pub const fn open(self) -> Self {
        Range {
            min_open: true,
            ..self
        }
    }

    /// The same range without its upper bound.
    pub const fn open_above(self) -> Self {
        Range {
            max_open: true,
            ..self
        }
    }

    /// The same range, ±∞ allowed.
    pub const fn or_infinite(self) -> Self {
        Range {
            infinite: true,
            ..self
        }
    }

    /// Whether `v` lies in the range; the reason if not.
    pub fn check(&self, v: f64) -> std::result::Result<(), String> {
        if v.is_nan() || (v.is_infinite() && !self.infinite) {
            return Err("must be finite".into());
        }
        if v.is_infinite() {
            // An inactive limit: the bounds are for finite values.
            return Ok(());
        }
        if self.min_open && !(v > self.min) {
            return Err(format!("must be > {}", self.min));
        }
        if v < self.min {
            return Err(format!("must be ≥ {}", self.min));
        }
        if self.max_open && !(v < self.max) {
            return Err(format!("must be < {}", self.max));
        }
        if v > self.max {
            return Err(format!("must be ≤ {}", self.max));
        }
        Ok(())
    }

    /// `[min, max]` as a reader writes it.
    pub fn describe(&self) -> String {
        let lo = if self.min == f64::NEG_INFINITY {
            "(−∞".to_string()
        } else if self.min_open {
            format!("({}", self.min)
        } else {
            format!("[{}", self.min)
        };
        let hi = if self.max == f64::INFINITY {
            "∞)".to_string()
        } else if self.max_open {
            format!("{})", self.max)
        } else {
            format!("{}]", self.max)
        };
        let inf = if self.infinite { ", ±∞ = off" } else { "" };
        format!("{lo}, {hi}{inf}")
    }
}

/// How a parameter appears in an FMU's variable table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fmu {
    /// The variable's name.
    pub name: &'static str,
    /// May change between steps (FMI `tunable`); else fixed at initialisation.
    pub tunable: bool,
    /// A narrower range the FMU declares (e.g. an order bounded by its
    /// fixed-size `theta0` array); `None`: the parameter's own.
    pub range: Option<Range>,
}

/// One parameter of configurations of type `T`.
pub struct Param<T: 'static> {
    /// The `--set` key, `group.field`; `None` for an FMU-only parameter.
    pub key: Option<&'static str>,
    /// The FMU variable; `None` for a simulation-only parameter.
    pub fmu: Option<Fmu>,
    /// Its values.
    pub kind: Kind,
    /// Unit, one of the FMUs' unit names (`s`, `rad`, `Pa`, …).
    pub unit: Option<&'static str>,
    /// The values the library accepts.
    pub range: Range,
    /// One line for the user.
    pub doc: &'static str,
    /// Reads the value (flags 0/1, choices 1, 2, …).
    pub get: fn(&T) -> f64,
    /// Writes a value that [`Param::check`] accepted.
    pub set: fn(&mut T, f64),
}

impl<T> Clone for Param<T> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<T> Copy for Param<T> {}

impl<T> std::fmt::Debug for Param<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Param")
            .field("key", &self.key)
            .field("fmu", &self.fmu.map(|m| m.name))
            .finish()
    }
}

impl<T> Param<T> {
    /// A parameter read and written by `get` and `set`; key, FMU name,
    /// unit, range and description are added with the builder methods.
    pub const fn new(kind: Kind, get: fn(&T) -> f64, set: fn(&mut T, f64)) -> Self {
        let range = match kind {
            Kind::Real => Range::ANY,
            Kind::Count => Range::new(0.0, MAX_COUNT),
            Kind::Flag => Range::new(0.0, 1.0),
            Kind::Choice(items) | Kind::Preset(items) => Range::new(1.0, items.len() as f64),
        };
        Param {
            key: None,
            fmu: None,
            kind,
            unit: None,
            range,
            doc: "",
            get,
            set,
        }
    }
    /// Its `--set` key.
    pub const fn key(self, key: &'static str) -> Self {
        Param {
            key: Some(key),
            ..self
        }
    }
    /// A fixed FMU parameter named `name`.
    pub const fn fmu_fixed(self, name: &'static str) -> Self {
        self.fmu_var(name, false)
    }
    /// A tunable FMU parameter named `name`.
    pub const fn fmu_tunable(self, name: &'static str) -> Self {
        self.fmu_var(name, true)
    }
    const fn fmu_var(self, name: &'static str, tunable: bool) -> Self {
        Param {
            fmu: Some(Fmu {
                name,
                tunable,
                range: None,
            }),
            ..self
        }
    }
    /// The narrower range the FMU declares (after `fmu_*`).
    pub const fn fmu_range(self, range: Range) -> Self {
        let fmu = match self.fmu {
            Some(f) => Some(Fmu {
                range: Some(range),
                ..f
            }),
            None => None,
        };
        Param { fmu, ..self }
    }
    /// Its unit.
    pub const fn unit(self, unit: &'static str) -> Self {
        Param {
            unit: Some(unit),
            ..self
        }
    }
    /// Its range.
    pub const fn range(self, range: Range) -> Self {
        Param { range, ..self }
    }
    /// Its description.
    pub const fn doc(self, doc: &'static str) -> Self {
        Param { doc, ..self }
    }

    /// The range an FMU declares for it.
    pub fn fmu_range_or_own(&self) -> Range {
        self.fmu.and_then(|f| f.range).unwrap_or(self.range)
    }

    /// The name errors give it: the key, else the FMU name.
    pub fn name(&self) -> &'static str {
        self.key
            .or(self.fmu.map(|f| f.name))
            .unwrap_or("(unnamed parameter)")
    }

    /// Whether `v` is one of its values, naming `name` (the key as the
    /// user wrote it) in the error.
    pub fn check(&self, name: &str, v: f64) -> Result<()> {
        if self.kind != Kind::Real && v.fract() != 0.0 {
            return Err(Error::invalid(name, v, "must be a whole number"));
        }
        self.range
            .check(v)
            .map_err(|reason| Error::invalid(name, v, reason))
    }

    /// The value `text` means, checked against the range.
    pub fn parse(&self, name: &str, text: &str) -> Result<f64> {
        let text = text.trim();
        let v = match self.kind {
            // A count is read as a number too, so that `check` tells -1 or
            // 1.5 what is wrong with it (the range, whole numbers).
            // A whole number beyond 2⁵³ would round on its way into f64.
            Kind::Count
                if text
                    .parse::<i128>()
                    .is_ok_and(|i| i.unsigned_abs() > MAX_COUNT as u128) =>
            {
                return Err(Error::invalid(
                    name,
                    text,
                    format!(
                        "must be ≤ {MAX_COUNT} (the largest whole number an f64 holds exactly)"
                    ),
                ));
            }
            Kind::Real | Kind::Count => text.parse::<f64>().map_err(|_| {
                let expected = if self.kind == Kind::Count {
                    "expected a whole number"
                } else {
                    "expected a number"
                };
                Error::invalid(name, text, expected)
            })?,
            Kind::Flag => match text {
                "true" | "1" | "on" | "yes" => 1.0,
                "false" | "0" | "off" | "no" => 0.0,
                _ => return Err(Error::invalid(name, text, "expected true or false")),
            },
            Kind::Choice(items) | Kind::Preset(items) => {
                match items.iter().position(|i| *i == text) {
                    Some(i) => (i + 1) as f64,
                    None => {
                        return Err(Error::invalid(
                            name,
                            text,
                            format!("expected {}", alternatives(items)),
                        ))
                    }
                }
            }
        };
        self.check(name, v)?;
        Ok(v)
    }

    /// `v` as the command line writes it.
    pub fn format(&self, v: f64) -> String {
        match self.kind {
            Kind::Flag => (v != 0.0).to_string(),
            Kind::Choice(items) | Kind::Preset(items) => items
                .get((v as usize).wrapping_sub(1))
                .map_or_else(|| v.to_string(), |s| s.to_string()),
            _ if v == f64::INFINITY => "inf".into(),
            _ if v == f64::NEG_INFINITY => "-inf".into(),
            _ => v.to_string(),
        }
    }
}

/// The largest whole number a count parameter may take: every integer up
/// to 2⁵³ is exact in the f64 the registry carries values in.
pub const MAX_COUNT: f64 = 9_007_199_254_740_992.0;

/// "a or b", "a, b or c".
fn alternatives(items: &[&str]) -> String {
    match items {
        [] => String::new(),
        [one] => one.to_string(),
        [rest @ .., last] => format!("{} or {last}", rest.join(", ")),
    }
}

/// The parameter of `table` with key `key`.
pub fn find<'a, T>(table: &'a [Param<T>], key: &str) -> Option<&'a Param<T>> {
    table.iter().find(|p| p.key == Some(key))
}

/// The parameter of `table` whose FMU variable is `name`.
pub fn find_fmu<'a, T>(table: &'a [Param<T>], name: &str) -> Option<&'a Param<T>> {
    table.iter().find(|p| p.fmu.is_some_and(|f| f.name == name))
}

/// Every `--set` key, for help texts: the plants', the controller's, the
/// loop's and the run's.
pub fn keys() -> Vec<&'static str> {
    fn of<T>(t: &[Param<T>]) -> impl Iterator<Item = &'static str> + '_ {
        t.iter().filter_map(|p| p.key)
    }
    of(plant::FLEXIBLE_LINK)
        .chain(of(plant::HYDRAULIC_ARM))
        .chain(of(controller::CONTROLLER))
        .chain(of(run::LOOP))
        .chain(of(run::RUN))
        .collect()
}

/// One table of `docs/parameters.md`: key, FMU name, unit, range,
/// default(s), description. `defaults` are labelled instances whose values
/// fill the default column (the first in full, the others where they differ).
fn markdown_table<T>(out: &mut String, table: &[Param<T>], defaults: &[(&str, &T)]) {
    out.push_str("| `--set` key | FMU name | unit | range | default | description |\n");
    out.push_str("|---|---|---|---|---|---|\n");
    for p in table {
        let key = p.key.map_or("—".to_string(), |k| format!("`{k}`"));
        let fmu = p.fmu.map_or("—".to_string(), |f| {
            let var = if f.tunable { "tunable" } else { "fixed" };
            match f.range {
                Some(r) if r != p.range => {
                    format!("`{}` ({var}, FMU range {})", f.name, r.describe())
                }
                _ => format!("`{}` ({var})", f.name),
            }
        });
        let range = match p.kind {
            Kind::Flag => "true, false".to_string(),
            Kind::Choice(items) | Kind::Preset(items) => items.join(", "),
            _ => p.range.describe(),
        };
        let default = if matches!(p.kind, Kind::Preset(_)) {
            "—".to_string()
        } else {
            let first = (p.get)(defaults[0].1);
            let mut d = p.format(first);
            for (label, t) in &defaults[1..] {
                let v = (p.get)(t);
                if v.to_bits() != first.to_bits() {
                    d.push_str(&format!(" ({label}: {})", p.format(v)));
                }
            }
            d
        };
        out.push_str(&format!(
            "| {key} | {fmu} | {} | {range} | {default} | {} |\n",
            p.unit.unwrap_or(""),
            p.doc.replace('|', "\\|")
        ));
    }
}

/// `docs/parameters.md`: every parameter of the registry, table by table.
/// `gpcmod params` prints it; a test checks the committed file is current.
pub fn markdown() -> String {
    let mut s = String::from(
        "# Parameters\n\n\
         Every tunable parameter, generated from the registry in `src/params/` \
         (`cargo run --release -- params > docs/parameters.md`; `tests/params.rs` \
         checks that this file is current). A `--set` key applies to every loop; \
         `estimator2.*`, `gpc1.*`, `mod2.*`, `setpoint2.*` to one loop (1-based). \
         FMU names are the variables of `modelDescription.xml`; a value outside the \
         range is refused by `--set` and by `fmi2Set*`, naming the parameter. \
         Cross-parameter rules (e.g. N2 ≥ N1, T_U ≤ T_Cmin) are checked when a run \
         starts or the FMU is initialised.\n\n",
    );
    let tuning = Tuning::default();
    let hydraulic = Tuning {
        mod_config: crate::order::ModConfig::hydraulic(),
        ..Tuning::default()
    };
    s.push_str(
        "## Controller and MOD (`GpcMod.fmu`)\n\n\
         Defaults are the library's (`AdaptiveGpcConfig::default`, `ModConfig::default` = \
         the `flexible-link` preset); where the `hydraulic` preset differs it is given \
         in brackets. The scenarios set their own tuning (`gpcmod scenarios`).\n\n",
    );
    markdown_table(
        &mut s,
        controller::CONTROLLER,
        &[("default", &tuning), ("hydraulic", &hydraulic)],
    );
    s.push_str("\n## Flexible link (`FlexibleLink.fmu`)\n\n");
    markdown_table(
        &mut s,
        plant::FLEXIBLE_LINK,
        &[("default", &plant::SampledLink::default())],
    );
    s.push_str("\n## Hydraulic arm (`HydraulicArm.fmu`)\n\n");
    markdown_table(
        &mut s,
        plant::HYDRAULIC_ARM,
        &[("default", &plant::ArmSettings::default())],
    );
    s.push_str(
        "\n## Loop (simulation only)\n\n\
         Defaults are those of the flexible-link scenarios' loop.\n\n",
    );
    let link = crate::sim::scenario::find("fig3.2").expect("built-in scenario");
    markdown_table(&mut s, run::LOOP, &[("default", &link.config.loops[0])]);
    s.push_str(
        "\n## Run (simulation only)\n\nDefaults are those of the flexible-link scenarios.\n\n",
    );
    markdown_table(&mut s, run::RUN, &[("default", &link.config)]);
    s
}
