//! The FMI 2.0 Co-Simulation state machine (FMI 2.0.4, section 4.2.4) as a
//! table of the calls allowed in each state, after the Reference FMUs'
//! approach: every call is checked here before it touches the model.

/// States of a Co-Simulation slave.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FmuState {
    /// After fmi2Instantiate or fmi2Reset.
    Instantiated,
    /// Between fmi2EnterInitializationMode and fmi2ExitInitializationMode.
    InitializationMode,
    /// slaveInitialized, stepComplete: ready for fmi2DoStep.
    StepComplete,
    /// A step failed (fmi2Discard): outputs may be read, then terminate or reset.
    StepFailed,
    /// After fmi2Terminate.
    Terminated,
    /// After a call returned fmi2Error.
    Error,
}

impl FmuState {
    /// Stable code for serialized states.
    pub fn code(self) -> usize {
        self as usize
    }

    /// The state of a code written by [`code`](Self::code).
    pub fn from_code(code: usize) -> Option<Self> {
        use FmuState::*;
        [
            Instantiated,
            InitializationMode,
            StepComplete,
            StepFailed,
            Terminated,
            Error,
        ]
        .get(code)
        .copied()
    }
}

/// The calls whose admissibility depends on the state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Call {
    /// fmi2SetDebugLogging.
    SetDebugLogging,
    /// fmi2SetupExperiment.
    SetupExperiment,
    /// fmi2EnterInitializationMode.
    EnterInitializationMode,
    /// fmi2ExitInitializationMode.
    ExitInitializationMode,
    /// fmi2Terminate.
    Terminate,
    /// fmi2Reset.
    Reset,
    /// fmi2GetReal/Integer/Boolean/String.
    Get,
    /// fmi2SetReal/Integer/Boolean/String (which variables may be set is
    /// decided per variable, see [`crate::fmi::instance`]).
    Set,
    /// fmi2GetFMUstate, fmi2SetFMUstate, fmi2FreeFMUstate, and the
    /// serialization functions.
    StateSnapshot,
    /// fmi2GetDirectionalDerivative (not provided).
    DirectionalDerivative,
    /// fmi2SetRealInputDerivatives (not provided).
    SetInputDerivatives,
    /// fmi2GetRealOutputDerivatives (not provided).
    GetOutputDerivatives,
    /// fmi2DoStep.
    DoStep,
    /// fmi2CancelStep (only for an asynchronous step, which these FMUs never run).
    CancelStep,
    /// fmi2GetStatus and the typed status getters.
    GetStatus,
}

/// Whether `call` is allowed in `state` (FMI 2.0.4, table in 4.2.4).
pub fn allowed(call: Call, state: FmuState) -> bool {
    use Call::*;
    use FmuState::*;
    match call {
        SetDebugLogging | Reset | StateSnapshot => true,
        SetupExperiment | EnterInitializationMode => state == Instantiated,
        ExitInitializationMode => state == InitializationMode,
        Terminate => matches!(state, StepComplete | StepFailed),
        Get | DirectionalDerivative => {
            matches!(
                state,
                InitializationMode | StepComplete | StepFailed | Terminated | Error
            )
        }
        Set => matches!(state, Instantiated | InitializationMode | StepComplete),
        SetInputDerivatives => matches!(state, Instantiated | InitializationMode | StepComplete),
        GetOutputDerivatives => matches!(state, StepComplete | StepFailed | Terminated | Error),
        DoStep => state == StepComplete,
        CancelStep => false,
        GetStatus => matches!(state, StepComplete | StepFailed | Terminated),
    }
}
