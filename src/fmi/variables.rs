//! The variable table of an FMU: the one description that both the runtime
//! (value checks, get/set rules) and `modelDescription.xml` are made from.

use crate::error::{Error, Result};

/// FMI 2.0 base type of a variable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VarType {
    /// fmi2Real.
    Real,
    /// fmi2Integer.
    Integer,
    /// fmi2Boolean.
    Boolean,
    /// An Integer whose values are the items of the named
    /// `SimpleType` (values 1, 2, …).
    Enumeration(&'static str),
}

impl VarType {
    /// The FMI type the master reads and writes it with.
    pub fn access(&self) -> &'static str {
        match self {
            VarType::Real => "Real",
            VarType::Integer | VarType::Enumeration(_) => "Integer",
            VarType::Boolean => "Boolean",
        }
    }

    /// The FMI 3 type it is read and written with (FMI 3 enumerations
    /// are Int64).
    pub fn access_fmi3(&self) -> &'static str {
        match self {
            VarType::Real => "Float64",
            VarType::Integer => "Int32",
            VarType::Enumeration(_) => "Int64",
            VarType::Boolean => "Boolean",
        }
    }
}

/// FMI causality (the subset these FMUs use).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Causality {
    /// A parameter.
    Parameter,
    /// An input.
    Input,
    /// An output.
    Output,
}

/// FMI variability (the subset these FMUs use).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Variability {
    /// Set before initialisation ends, then constant.
    Fixed,
    /// May change between steps.
    Tunable,
    /// Changes only at sample instants.
    Discrete,
    /// May change continuously.
    Continuous,
}

/// One model variable. Its value reference is its index in the table.
#[derive(Debug, Clone, PartialEq)]
pub struct Variable {
    /// Name (structured naming: `theta0[3]`).
    pub name: String,
    /// Type.
    pub ty: VarType,
    /// Causality.
    pub causality: Causality,
    /// Variability.
    pub variability: Variability,
    /// Start value (parameters and inputs; outputs are calculated).
    pub start: f64,
    /// Smallest allowed value.
    pub min: Option<f64>,
    /// Largest allowed value.
    pub max: Option<f64>,
    /// Whether ±∞ is a legal value (a limit that is off).
    pub allow_infinite: bool,
    /// `min` itself is refused (the modelDescription cannot say so; the
    /// check does).
    pub min_open: bool,
    /// `max` itself is refused.
    pub max_open: bool,
    /// Unit, one of the spec's [`Unit`]s.
    pub unit: Option<&'static str>,
    /// One line for the master's user.
    pub description: String,
}

impl Variable {
    fn new(name: &str, ty: VarType, causality: Causality, variability: Variability) -> Self {
        Variable {
            name: name.to_string(),
            ty,
            causality,
            variability,
            start: 0.0,
            min: None,
            max: None,
            allow_infinite: false,
            min_open: false,
            max_open: false,
            unit: None,
            description: String::new(),
        }
    }
    /// A Real parameter.
    pub fn real_parameter(name: &str, variability: Variability, start: f64) -> Self {
        Variable {
            start,
            ..Variable::new(name, VarType::Real, Causality::Parameter, variability)
        }
    }
    /// An Integer parameter.
    pub fn integer_parameter(name: &str, variability: Variability, start: i32) -> Self {
        Variable {
            start: start as f64,
            ..Variable::new(name, VarType::Integer, Causality::Parameter, variability)
        }
    }
    /// A Boolean parameter.
    pub fn boolean_parameter(name: &str, variability: Variability, start: bool) -> Self {
        Variable {
            start: start as i32 as f64,
            ..Variable::new(name, VarType::Boolean, Causality::Parameter, variability)
        }
    }
    /// An enumeration parameter of type `type_name`, start = item number.
    pub fn enum_parameter(
        name: &str,
        type_name: &'static str,
        variability: Variability,
        start: i32,
    ) -> Self {
        Variable {
            start: start as f64,
            ..Variable::new(
                name,
                VarType::Enumeration(type_name),
                Causality::Parameter,
                variability,
            )
        }
    }
    /// A continuous Real input.
    pub fn real_input(name: &str, start: f64) -> Self {
        Variable {
            start,
            ..Variable::new(
                name,
                VarType::Real,
                Causality::Input,
                Variability::Continuous,
            )
        }
    }
    /// An output.
    pub fn output(name: &str, ty: VarType, variability: Variability) -> Self {
        Variable::new(name, ty, Causality::Output, variability)
    }
    /// Sets the range.
    pub fn range(mut self, min: f64, max: f64) -> Self {
        self.min = Some(min);
        self.max = Some(max);
        self
    }
    /// Sets the lower bound.
    pub fn min(mut self, min: f64) -> Self {
        self.min = Some(min);
        self
    }
    /// Allows ±∞ (an inactive limit).
    pub fn infinite_ok(mut self) -> Self {
        self.allow_infinite = true;
        self
    }
    /// Sets the unit.
    pub fn unit(mut self, unit: &'static str) -> Self {
        self.unit = Some(unit);
        self
    }
    /// Sets the description.
    pub fn describe(mut self, text: impl Into<String>) -> Self {
        self.description = text.into();
        self
    }

    /// The FMU parameter of registry entry `p` (which has an FMU name),
    /// its start value read from `defaults`: Real, Integer (counts and
    /// choices) or Boolean, with the range the entry declares for the FMU.
    ///
    /// # Panics
    /// If `p` has no FMU name: a programming error in a model's table.
    pub fn from_param<T>(p: &crate::params::Param<T>, defaults: &T) -> Self {
        use crate::params::Kind;
        let fmu = p.fmu.expect("an FMU parameter");
        let variability = if fmu.tunable {
            Variability::Tunable
        } else {
            Variability::Fixed
        };
        let ty = match p.kind {
            Kind::Real => VarType::Real,
            Kind::Count | Kind::Choice(_) | Kind::Preset(_) => VarType::Integer,
            Kind::Flag => VarType::Boolean,
        };
        let range = p.fmu_range_or_own();
        let bounded = ty != VarType::Boolean;
        let mut v = Variable {
            start: (p.get)(defaults),
            min: (bounded && range.min.is_finite()).then_some(range.min),
            max: (bounded && range.max.is_finite()).then_some(range.max),
            allow_infinite: range.infinite,
            min_open: bounded && range.min_open,
            max_open: bounded && range.max_open,
            unit: p.unit,
            description: p.doc.to_string(),
            ..Variable::new(fmu.name, ty, Causality::Parameter, variability)
        };
        if v.unit == Some("") {
            v.unit = None;
        }
        v
    }

    /// Checks a value the master writes: finite (unless allowed), integral
    /// for Integer types, within [min, max], a declared item for enumerations.
    pub fn check(&self, value: f64, enums: &[EnumType]) -> Result<()> {
        let fail = |reason: String| Err(Error::invalid(self.name.clone(), value, reason));
        if value.is_nan() || (value.is_infinite() && !self.allow_infinite) {
            return fail("must be finite".into());
        }
        if self.ty != VarType::Real && value.fract() != 0.0 {
            return fail("must be an integer".into());
        }
        if value.is_infinite() {
            // Allowed above: an inactive limit, beside the finite range.
            return Ok(());
        }
        if let Some(min) = self.min {
            if self.min_open && !(value > min) {
                return fail(format!("must be > {min}"));
            }
            if value < min {
                return fail(format!("must be ≥ {min}"));
            }
        }
        if let Some(max) = self.max {
            if self.max_open && !(value < max) {
                return fail(format!("must be < {max}"));
            }
            if value > max {
                return fail(format!("must be ≤ {max}"));
            }
        }
        if let VarType::Enumeration(t) = self.ty {
            let n = enums
                .iter()
                .find(|e| e.name == t)
                .map_or(0, |e| e.items.len());
            if value < 1.0 || value > n as f64 {
                return fail(format!("must be an item of {t} (1..={n})"));
            }
        }
        Ok(())
    }
}

/// A unit with its SI base-unit exponents.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Unit {
    /// Name, as variables refer to it.
    pub name: &'static str,
    /// Exponents of kg, m, s, A, K, mol, cd, rad.
    pub exponents: [i32; 8],
}

/// The units these FMUs use.
pub const UNITS: &[Unit] = &[
    Unit {
        name: "s",
        exponents: [0, 0, 1, 0, 0, 0, 0, 0],
    },
    Unit {
        name: "m",
        exponents: [0, 1, 0, 0, 0, 0, 0, 0],
    },
    Unit {
        name: "rad",
        exponents: [0, 0, 0, 0, 0, 0, 0, 1],
    },
    Unit {
        name: "rad/s",
        exponents: [0, 0, -1, 0, 0, 0, 0, 1],
    },
    Unit {
        name: "N.m",
        exponents: [1, 2, -2, 0, 0, 0, 0, 0],
    },
    Unit {
        name: "N.m.s/rad",
        exponents: [1, 2, -1, 0, 0, 0, 0, -1],
    },
    Unit {
        name: "kg.m2",
        exponents: [1, 2, 0, 0, 0, 0, 0, 0],
    },
    Unit {
        name: "Pa",
        exponents: [1, -1, -2, 0, 0, 0, 0, 0],
    },
    Unit {
        name: "m/s2",
        exponents: [0, 1, -2, 0, 0, 0, 0, 0],
    },
];

/// An enumeration type (`SimpleType`).
#[derive(Debug, Clone, PartialEq)]
pub struct EnumType {
    /// Type name.
    pub name: &'static str,
    /// (item name, description), values 1, 2, … in order.
    pub items: &'static [(&'static str, &'static str)],
}

/// `DefaultExperiment`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DefaultExperiment {
    /// Start time \[s\].
    pub start: f64,
    /// Stop time \[s\].
    pub stop: f64,
    /// Suggested communication step \[s\].
    pub step: f64,
}

/// Log categories every FMU declares (`fmi2SetDebugLogging` filters by them).
pub const LOG_CATEGORIES: &[(&str, &str)] = &[
    ("logEvents", "Order changes, rebuilt models, resets"),
    ("logStatusWarning", "Calls that returned fmi2Warning"),
    ("logStatusDiscard", "Calls that returned fmi2Discard"),
    (
        "logStatusError",
        "Calls that returned fmi2Error (always reported)",
    ),
    ("logCalls", "Every call of the FMI API"),
];

/// Everything that describes one FMU.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelSpec {
    /// `modelName` and `modelIdentifier`.
    pub identifier: &'static str,
    /// One paragraph.
    pub description: &'static str,
    /// The variables; value reference = index.
    pub variables: Vec<Variable>,
    /// Enumeration types used.
    pub enums: Vec<EnumType>,
    /// Default experiment.
    pub default_experiment: DefaultExperiment,
    /// A paragraph for `documentation/index.html`: how to connect it.
    pub usage: &'static str,
    /// The FMI 2 GUID: a hash of the rest of the FMI 2 model description.
    pub guid: String,
    /// The FMI 3 `instantiationToken`: the same hash of the FMI 3 one.
    pub token3: String,
    /// The FMI 3 view of the table, indexed by value reference: the
    /// number of elements of the FMI 3 variable that starts at this
    /// reference (1 for a scalar, n for the array `name[1]`…`name[n]`),
    /// 0 for the later elements of an array, which FMI 3 does not name.
    pub fmi3_lengths: Vec<u32>,
}

/// The FMI 3 value reference of the independent variable `time` (FMI 3
/// requires one; FMI 2 has none): far above any table's references, so
/// that variables appended to a table never move it.
pub const FMI3_TIME_VR: u32 = 1 << 20;

/// `("theta0", 3)` for the structured name `theta0[3]`.
fn array_element(name: &str) -> Option<(&str, u32)> {
    let (base, rest) = name.split_once('[')?;
    let index = rest.strip_suffix(']')?.parse().ok()?;
    Some((base, index))
}

/// [`ModelSpec::fmi3_lengths`] of `variables`: each run of `base[1]`,
/// `base[2]`, … in consecutive references is one FMI 3 array.
fn fmi3_lengths(variables: &[Variable]) -> Vec<u32> {
    let mut lengths = vec![1; variables.len()];
    let mut i = 0;
    while i < variables.len() {
        if let Some((base, 1)) = array_element(&variables[i].name) {
            let mut n = 1;
            while variables
                .get(i + n)
                .and_then(|v| array_element(&v.name))
                .is_some_and(|(b, k)| b == base && k as usize == n + 1)
            {
                lengths[i + n] = 0;
                n += 1;
            }
            lengths[i] = n as u32;
            i += n;
        } else {
            i += 1;
        }
    }
    lengths
}

impl ModelSpec {
    /// A spec; its GUID is computed from the model description it generates.
    pub fn new(
        identifier: &'static str,
        description: &'static str,
        variables: Vec<Variable>,
        enums: Vec<EnumType>,
        default_experiment: DefaultExperiment,
        usage: &'static str,
    ) -> Self {
        let mut spec = ModelSpec {
            identifier,
            description,
            variables,
            enums,
            default_experiment,
            usage,
            guid: String::new(),
            token3: String::new(),
            fmi3_lengths: Vec::new(),
        };
        spec.fmi3_lengths = fmi3_lengths(&spec.variables);
        spec.guid = super::description::guid_of(&super::description::model_description(&spec));
        spec.token3 = super::description::guid_of(&super::description3::model_description(&spec));
        spec
    }

    /// The model's identifier in the FMI version of `api`: the GUID or the
    /// instantiation token.
    pub fn token(&self, api: super::instance::Api) -> &str {
        match api {
            super::instance::Api::Fmi2 => &self.guid,
            super::instance::Api::Fmi3 => &self.token3,
        }
    }

    /// The value reference of `name`.
    ///
    /// # Panics
    /// If the table has no such variable: a programming error in a model.
    pub fn vr(&self, name: &str) -> u32 {
        self.find(name)
            .unwrap_or_else(|| panic!("{}: no variable {name}", self.identifier))
    }

    /// The value reference of `name`, if declared.
    pub fn find(&self, name: &str) -> Option<u32> {
        self.variables
            .iter()
            .position(|v| v.name == name)
            .map(|i| i as u32)
    }

    /// The FMI 3 variables: (name, value reference, element count), in
    /// table order; an array is named without its index and has the value
    /// reference of its first element.
    pub fn fmi3_variables(&self) -> impl Iterator<Item = (&str, u32, u32)> + '_ {
        self.variables
            .iter()
            .zip(&self.fmi3_lengths)
            .enumerate()
            .filter(|(_, (_, n))| **n > 0)
            .map(|(vr, (v, n))| {
                let name = match *n {
                    1 => v.name.as_str(),
                    _ => array_element(&v.name).map_or(v.name.as_str(), |(b, _)| b),
                };
                (name, vr as u32, *n)
            })
    }

    /// The start values, indexed by value reference.
    pub fn start_values(&self) -> Values {
        Values(self.variables.iter().map(|v| v.start).collect())
    }
}

/// The current value of every variable, indexed by value reference
/// (Integer and Boolean values held exactly as f64).
#[derive(Debug, Clone, PartialEq)]
pub struct Values(pub Vec<f64>);

impl Values {
    /// Value of `vr`.
    pub fn get(&self, vr: u32) -> f64 {
        self.0[vr as usize]
    }
    /// Sets `vr`.
    pub fn set(&mut self, vr: u32, v: f64) {
        self.0[vr as usize] = v;
    }
    /// Value of the named variable of `spec`.
    pub fn by_name(&self, spec: &ModelSpec, name: &str) -> f64 {
        self.get(spec.vr(name))
    }
}

/// `target` with every FMU parameter of `table` set to its value in `values`.
pub fn apply_params<T>(
    table: &[crate::params::Param<T>],
    spec: &ModelSpec,
    values: &Values,
    target: &mut T,
) {
    for p in table {
        if let Some(f) = p.fmu {
            (p.set)(target, values.by_name(spec, f.name));
        }
    }
}

/// The values of every FMU parameter of `table` as `target` has them.
pub fn params_of<T>(table: &[crate::params::Param<T>], target: &T) -> Vec<(&'static str, f64)> {
    table
        .iter()
        .filter_map(|p| p.fmu.map(|f| (f.name, (p.get)(target))))
        .collect()
}
