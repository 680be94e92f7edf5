//! RideLab as an FMI 3.0 co-simulation FMU: the core's stepping plant
//! ([`ridelab_model::sim::Stepper`]) behind the FMI C API, so that Simulink, Dymola,
//! OpenModelica, FMPy or a HIL rig can close the loop with their own controller.
//!
//! Written by hand rather than with fmi-export 0.3: that crate builds its bindings with bindgen
//! (libclang, absent on these machines), gives no units, and its string getter returns freed
//! memory; the C API this FMU needs is a dozen real functions (the rest answer `fmi3Error`),
//! and the model description is generated from the one table of variables below
//! ([`VARIABLES`]), so the two cannot disagree.
//!
//! The FMU's variables: `time`; the parameters `preset` (a built-in scenario, default case1),
//! `scenario` (a scenario's JSON over the preset, default none) and `mode` (`external`: the
//! input `valve_cmd` drives the valve; `none`, `arc`, `prc`: the built-in mode runs inside);
//! the input `valve_cmd` (V); the outputs of [`Sample`]: `p_a`, `p_b`, `pressure_load` (Pa),
//! `boom_angle` (rad), `cylinder_position` (m), `cabin_acc` (m/s²), `tire_force_front`,
//! `tire_force_rear` (N) and `valve_cmd_held` (V, the command the valve held: ARC's own in
//! mode `arc`). A communication step is a whole number of controller samples
//! (`arc.sample_time`, 2 ms by default); the run lasts until the importer's stop time (or the
//! scenario's duration without one).

use ridelab_model::sim::{Commander, Sample, StepError, Stepper};
use ridelab_model::Mode;
use std::ffi::{c_char, c_int, c_void, CStr, CString};

/// fmi3Status.
const OK: c_int = 0;
const DISCARD: c_int = 2;
const ERROR: c_int = 3;

/// The token the description and the instance agree on.
pub const INSTANTIATION_TOKEN: &str = "{8c4e810f-3df3-4a00-8276-176fa3c0bc5d}";
/// The library's name in the archive (`binaries/x86_64-linux/<id>.so`).
pub const MODEL_IDENTIFIER: &str = "ridelab";

/// What a variable is, for the description and the getters.
#[derive(Clone, Copy, Debug)]
pub enum Role {
    Time,
    /// A string parameter, its default.
    Text(&'static str),
    Input,
    /// An output: which sample field.
    Output(fn(&Sample) -> f64),
}

/// One variable: value reference, name, unit, role, description.
pub struct Variable {
    pub vr: u32,
    pub name: &'static str,
    pub unit: &'static str,
    pub role: Role,
    pub description: &'static str,
}

const fn v(vr: u32, name: &'static str, unit: &'static str, role: Role, description: &'static str) -> Variable {
    Variable { vr, name, unit, role, description }
}

/// Every variable of the FMU, in value-reference order.
pub const VARIABLES: &[Variable] = &[
    v(0, "time", "s", Role::Time, "simulation time"),
    v(1, "preset", "", Role::Text("case1"), "the built-in scenario the run starts from (ridelab presets lists them)"),
    v(
        2,
        "scenario",
        "",
        Role::Text(""),
        "a scenario's JSON laid over the preset (any subset; empty: the preset as it is)",
    ),
    v(
        3,
        "mode",
        "",
        Role::Text("external"),
        "external: valve_cmd drives the valve; none, arc, prc: that built-in mode runs inside",
    ),
    v(
        10,
        "valve_cmd",
        "V",
        Role::Input,
        "the valve command, held over each controller sample (within the valve's command limit, 10 V)",
    ),
    v(20, "p_a", "Pa", Role::Output(|s| s.p_a), "piston-side chamber pressure p_A (gauge)"),
    v(21, "p_b", "Pa", Role::Output(|s| s.p_b), "rod-side chamber pressure p_B (gauge)"),
    v(22, "pressure_load", "Pa", Role::Output(|s| s.pressure_load), "load pressure p_L = p_A - alpha p_B (eq. 4.4)"),
    v(23, "boom_angle", "rad", Role::Output(|s| s.boom_angle_rad), "boom angle relative to the chassis"),
    v(24, "cylinder_position", "m", Role::Output(|s| s.cylinder_position), "piston position x_cyl (0 retracted)"),
    v(25, "cabin_acc", "m/s2", Role::Output(|s| s.cabin_acc), "vertical acceleration at the cab point"),
    v(26, "tire_force_front", "N", Role::Output(|s| s.tire_force_front), "front tire force (0 while airborne)"),
    v(27, "tire_force_rear", "N", Role::Output(|s| s.tire_force_rear), "rear tire force (0 while airborne)"),
    v(
        28,
        "valve_cmd_held",
        "V",
        Role::Output(|s| s.valve_cmd),
        "the command the valve held until this sample (ARC's own in mode arc)",
    ),
];

/// The units' definitions (SI base-unit exponents: kg, m, s, A, rad).
const UNITS: &[(&str, &str)] = &[
    ("s", r#"s="1""#),
    ("V", r#"kg="1" m="2" s="-3" A="-1""#),
    ("Pa", r#"kg="1" m="-1" s="-2""#),
    ("rad", r#"rad="1""#),
    ("m", r#"m="1""#),
    ("m/s2", r#"m="1" s="-2""#),
    ("N", r#"kg="1" m="1" s="-2""#),
];

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// The FMU's modelDescription.xml (FMI 3.0), from [`VARIABLES`].
pub fn model_description() -> String {
    let d = ridelab_model::Scenario::default();
    let mut x = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    x += &format!(
        "<fmiModelDescription fmiVersion=\"3.0\" modelName=\"RideLab wheel loader\" instantiationToken=\"{INSTANTIATION_TOKEN}\" \
         description=\"A 15 t wheel loader's ride: chassis, boom, tires, lift cylinders, valve; your ride controller in the loop (RideLab model {})\" \
         generationTool=\"RideLab cargo xtask fmu\" version=\"{}\" variableNamingConvention=\"flat\">\n",
        ridelab_model::MODEL_VERSION,
        env!("CARGO_PKG_VERSION")
    );
    x += &format!(
        "  <CoSimulation modelIdentifier=\"{MODEL_IDENTIFIER}\" canHandleVariableCommunicationStepSize=\"true\" \
         fixedInternalStepSize=\"{}\" canGetAndSetFMUState=\"false\" canSerializeFMUState=\"false\" \
         canBeInstantiatedOnlyOncePerProcess=\"false\" providesIntermediateUpdate=\"false\" hasEventMode=\"false\"/>\n",
        d.sim.dt
    );
    x += "  <UnitDefinitions>\n";
    for (name, base) in UNITS {
        x += &format!("    <Unit name=\"{}\"><BaseUnit {base}/></Unit>\n", xml_escape(name));
    }
    x += "  </UnitDefinitions>\n";
    x += &format!(
        "  <DefaultExperiment startTime=\"0\" stopTime=\"{}\" stepSize=\"{}\"/>\n",
        d.sim.duration, d.arc.sample_time
    );
    x += "  <ModelVariables>\n";
    for var in VARIABLES {
        let (name, desc) = (xml_escape(var.name), xml_escape(var.description));
        let unit = if var.unit.is_empty() { String::new() } else { format!(" unit=\"{}\"", xml_escape(var.unit)) };
        x += &match var.role {
            Role::Time => format!(
                "    <Float64 name=\"{name}\" valueReference=\"{}\" causality=\"independent\" variability=\"continuous\" description=\"{desc}\"{unit}/>\n",
                var.vr
            ),
            Role::Text(default) => format!(
                "    <String name=\"{name}\" valueReference=\"{}\" causality=\"parameter\" variability=\"fixed\" description=\"{desc}\"><Start value=\"{}\"/></String>\n",
                var.vr,
                xml_escape(default)
            ),
            Role::Input => format!(
                "    <Float64 name=\"{name}\" valueReference=\"{}\" causality=\"input\" variability=\"continuous\" start=\"0\" min=\"-{limit}\" max=\"{limit}\" description=\"{desc}\"{unit}/>\n",
                var.vr,
                limit = d.valve.command_limit
            ),
            Role::Output(_) => format!(
                "    <Float64 name=\"{name}\" valueReference=\"{}\" causality=\"output\" variability=\"continuous\" initial=\"calculated\" description=\"{desc}\"{unit}/>\n",
                var.vr
            ),
        };
    }
    x += "  </ModelVariables>\n  <ModelStructure>\n";
    let outputs: Vec<&Variable> = VARIABLES.iter().filter(|v| matches!(v.role, Role::Output(_))).collect();
    for o in &outputs {
        x += &format!("    <Output valueReference=\"{}\"/>\n", o.vr);
    }
    for o in &outputs {
        x += &format!("    <InitialUnknown valueReference=\"{}\"/>\n", o.vr);
    }
    x += "  </ModelStructure>\n</fmiModelDescription>\n";
    x
}

type LogMessage = Option<unsafe extern "C" fn(*mut c_void, c_int, *const c_char, *const c_char)>;

/// One instance of the FMU.
pub struct Instance {
    name: String,
    env: *mut c_void,
    log: LogMessage,
    /// The string parameters by value reference (`preset`, `scenario`, `mode`).
    texts: [CString; 3],
    /// The importer's start and stop time, s (from EnterInitializationMode).
    start: f64,
    stop: Option<f64>,
    time: f64,
    u: f64,
    stepper: Option<Stepper>,
    /// The latest sample (kept when the run has ended).
    sample: Option<Sample>,
    /// The controller's sample time, s: a communication step is a whole number of them.
    sample_time: f64,
}

impl Instance {
    fn new(name: String, env: *mut c_void, log: LogMessage) -> Instance {
        let text = |vr: u32| match VARIABLES.iter().find(|v| v.vr == vr).map(|v| v.role) {
            Some(Role::Text(d)) => CString::new(d).expect("defaults have no NUL"),
            _ => unreachable!("a text variable"),
        };
        Instance {
            name,
            env,
            log,
            texts: [text(1), text(2), text(3)],
            start: 0.0,
            stop: None,
            time: 0.0,
            u: 0.0,
            stepper: None,
            sample: None,
            sample_time: 0.0,
        }
    }

    fn say(&self, status: c_int, message: &str) {
        if let Some(log) = self.log {
            let category = CString::new(if status >= ERROR { "logStatusError" } else { "logAll" }).unwrap();
            let text = CString::new(format!("{}: {}", self.name, message.replace('\0', " "))).unwrap();
            // SAFETY: the importer's callback, with NUL-terminated strings that outlive the call.
            unsafe { log(self.env, status, category.as_ptr(), text.as_ptr()) };
        }
    }

    fn fail(&self, message: &str) -> c_int {
        self.say(ERROR, message);
        ERROR
    }

    /// The scenario from the parameters, its duration the importer's run (stop − start).
    fn build(&mut self) -> Result<(), String> {
        let text = |i: usize| self.texts[i].to_str().unwrap_or("").trim().to_string();
        let (preset, scenario, mode) = (text(0), text(1), text(2));
        let base = ridelab_model::presets::preset(&preset).ok_or_else(|| {
            let known: Vec<&str> = ridelab_model::presets::PRESETS.iter().map(|p| p.name).collect();
            format!("preset: unknown `{preset}`; known: {}", known.join(", "))
        })?;
        let patch: Option<serde_json::Value> = if scenario.is_empty() {
            None
        } else {
            Some(serde_json::from_str(&scenario).map_err(|e| format!("scenario: not JSON: {e}"))?)
        };
        let mut set = Vec::new();
        if let Some(stop) = self.stop {
            set.push(("sim.duration".to_string(), format!("{}", stop - self.start)));
        }
        let s =
            ridelab_model::resolve(&base, patch.as_ref(), &set).map_err(|e| e.prefixed("scenario.", "").to_string())?;
        let commander = match mode.as_str() {
            "external" => Commander::External,
            "none" => Commander::Builtin(Mode::None),
            "arc" => Commander::Builtin(Mode::Arc),
            "prc" => Commander::Builtin(Mode::Prc),
            other => return Err(format!("mode: `{other}` is none of external, none, arc, prc")),
        };
        for w in ridelab_model::plausible::warnings(&s) {
            self.say(1, &format!("warning: {w}"));
        }
        let stepper = Stepper::new(&s, commander, false).map_err(|e| format!("no equilibrium: {e}"))?;
        self.sample_time = stepper.sample_time();
        self.sample = stepper.sample();
        self.stepper = Some(stepper);
        self.time = self.start;
        Ok(())
    }

    /// Advance `h` seconds: a whole number of samples, each holding the input command.
    fn do_step(&mut self, t: f64, h: f64) -> Result<bool, (c_int, String)> {
        let st = self.stepper.as_mut().ok_or((ERROR, "DoStep before ExitInitializationMode".to_string()))?;
        let n = (h / self.sample_time).round();
        if n < 1.0 || (n * self.sample_time - h).abs() > 1e-9 * h.max(1.0) {
            return Err((
                ERROR,
                format!(
                    "the communication step {h} s is not a whole number of controller samples ({} s)",
                    self.sample_time
                ),
            ));
        }
        if (t - self.time).abs() > 1e-9 * t.abs().max(1.0) {
            return Err((ERROR, format!("DoStep at {t} s, but the FMU is at {} s", self.time)));
        }
        for _ in 0..n as u64 {
            match st.step(self.u) {
                Ok(Some(s)) => {
                    self.sample = Some(s);
                }
                Ok(None) => {
                    self.time = t + h;
                    return Ok(true);
                }
                Err(StepError::Ended { .. }) => return Err((DISCARD, "the run has ended (its stop time)".into())),
                Err(e) => return Err((ERROR, e.to_string())),
            }
        }
        self.time = t + h;
        Ok(false)
    }
}

/// The instance behind a handle; None for a null one.
///
/// # Safety
/// `p` is null or a handle from `fmi3InstantiateCoSimulation` not yet freed.
unsafe fn instance<'a>(p: *mut c_void) -> Option<&'a mut Instance> {
    // SAFETY: the caller's contract.
    unsafe { (p as *mut Instance).as_mut() }
}

/// Run `f` on the instance; a panic (a bug) is an error, never an unwind into the importer.
fn with(p: *mut c_void, f: impl FnOnce(&mut Instance) -> c_int) -> c_int {
    // SAFETY: FMI's contract: the importer passes the handle it was given.
    let Some(inst) = (unsafe { instance(p) }) else { return ERROR };
    let inst_ptr = inst as *mut Instance;
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| f(inst))) {
        Ok(status) => status,
        Err(_) => {
            // SAFETY: the same live instance (the closure's borrow has ended).
            unsafe { (*inst_ptr).say(ERROR, "internal error (a panic); the instance should be freed") };
            ERROR
        }
    }
}

/// A slice from an FMI array argument (empty for a null pointer with n = 0).
///
/// # Safety
/// `p` points to `n` valid elements, or n is 0.
unsafe fn slice<'a, T>(p: *const T, n: usize) -> &'a [T] {
    if n == 0 || p.is_null() {
        &[]
    } else {
        // SAFETY: the caller's contract.
        unsafe { std::slice::from_raw_parts(p, n) }
    }
}

#[unsafe(no_mangle)]
pub extern "C" fn fmi3GetVersion() -> *const c_char {
    c"3.0".as_ptr()
}

/// # Safety
/// FMI 3.0's contract for fmi3InstantiateCoSimulation.
#[unsafe(no_mangle)]
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn fmi3InstantiateCoSimulation(
    instance_name: *const c_char,
    instantiation_token: *const c_char,
    _resource_path: *const c_char,
    _visible: bool,
    _logging_on: bool,
    event_mode_used: bool,
    _early_return_allowed: bool,
    _required_intermediate_variables: *const u32,
    _n_required_intermediate_variables: usize,
    instance_environment: *mut c_void,
    log_message: LogMessage,
    _intermediate_update: *const c_void,
) -> *mut c_void {
    let text = |p: *const c_char| {
        if p.is_null() {
            String::new()
        } else {
            unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
        }
    };
    let inst = Instance::new(text(instance_name), instance_environment, log_message);
    if text(instantiation_token) != INSTANTIATION_TOKEN {
        inst.say(ERROR, "the instantiation token is not this FMU's (a model description of another build?)");
        return std::ptr::null_mut();
    }
    if event_mode_used {
        inst.say(ERROR, "this FMU has no event mode");
        return std::ptr::null_mut();
    }
    Box::into_raw(Box::new(inst)) as *mut c_void
}

/// # Safety
/// `p` is null or a live handle; it is not used after this.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3FreeInstance(p: *mut c_void) {
    if !p.is_null() {
        // SAFETY: a handle from fmi3InstantiateCoSimulation, freed once.
        drop(unsafe { Box::from_raw(p as *mut Instance) });
    }
}

#[unsafe(no_mangle)]
pub extern "C" fn fmi3SetDebugLogging(
    p: *mut c_void,
    _on: bool,
    _n: usize,
    _categories: *const *const c_char,
) -> c_int {
    with(p, |_| OK)
}

#[unsafe(no_mangle)]
pub extern "C" fn fmi3EnterInitializationMode(
    p: *mut c_void,
    _tolerance_defined: bool,
    _tolerance: f64,
    start_time: f64,
    stop_time_defined: bool,
    stop_time: f64,
) -> c_int {
    with(p, |inst| {
        inst.start = start_time;
        inst.stop = stop_time_defined.then_some(stop_time);
        inst.time = start_time;
        OK
    })
}

#[unsafe(no_mangle)]
pub extern "C" fn fmi3ExitInitializationMode(p: *mut c_void) -> c_int {
    with(p, |inst| match inst.build() {
        Ok(()) => OK,
        Err(e) => inst.fail(&e),
    })
}

#[unsafe(no_mangle)]
pub extern "C" fn fmi3EnterStepMode(p: *mut c_void) -> c_int {
    with(p, |_| OK)
}

#[unsafe(no_mangle)]
pub extern "C" fn fmi3Terminate(p: *mut c_void) -> c_int {
    with(p, |_| OK)
}

#[unsafe(no_mangle)]
pub extern "C" fn fmi3Reset(p: *mut c_void) -> c_int {
    with(p, |inst| {
        let (name, env, log) = (std::mem::take(&mut inst.name), inst.env, inst.log);
        *inst = Instance::new(name, env, log);
        OK
    })
}

/// # Safety
/// FMI 3.0's contract for fmi3DoStep (the out-pointers valid or null).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3DoStep(
    p: *mut c_void,
    current_communication_point: f64,
    communication_step_size: f64,
    _no_set_fmu_state_prior: bool,
    event_handling_needed: *mut bool,
    terminate_simulation: *mut bool,
    early_return: *mut bool,
    last_successful_time: *mut f64,
) -> c_int {
    with(p, |inst| {
        let put = |ptr: *mut bool, v: bool| {
            if !ptr.is_null() {
                // SAFETY: the importer's out-pointer.
                unsafe { *ptr = v };
            }
        };
        put(event_handling_needed, false);
        put(early_return, false);
        let outcome = inst.do_step(current_communication_point, communication_step_size);
        if !last_successful_time.is_null() {
            // SAFETY: the importer's out-pointer.
            unsafe { *last_successful_time = inst.time };
        }
        match outcome {
            Ok(ended) => {
                put(terminate_simulation, ended);
                OK
            }
            Err((status, message)) => {
                put(terminate_simulation, true);
                inst.say(status, &message);
                status
            }
        }
    })
}

/// # Safety
/// `vr` holds `nvr` references and `values` room for `n_values`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetFloat64(
    p: *mut c_void,
    vr: *const u32,
    nvr: usize,
    values: *mut f64,
    n_values: usize,
) -> c_int {
    with(p, |inst| {
        if nvr != n_values || (n_values > 0 && values.is_null()) {
            return inst.fail("GetFloat64: as many values as references, please");
        }
        // SAFETY: the importer's arrays.
        let vrs = unsafe { slice(vr, nvr) };
        for (i, r) in vrs.iter().enumerate() {
            let v = match VARIABLES.iter().find(|v| v.vr == *r).map(|v| v.role) {
                Some(Role::Time) => inst.time,
                Some(Role::Input) => inst.u,
                Some(Role::Output(f)) => inst.sample.as_ref().map_or(0.0, f),
                _ => return inst.fail(&format!("GetFloat64: {r} is no Float64 variable")),
            };
            // SAFETY: i < n_values.
            unsafe { *values.add(i) = v };
        }
        OK
    })
}

/// # Safety
/// `vr` holds `nvr` references and `values` `n_values` numbers.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetFloat64(
    p: *mut c_void,
    vr: *const u32,
    nvr: usize,
    values: *const f64,
    n_values: usize,
) -> c_int {
    with(p, |inst| {
        if nvr != n_values {
            return inst.fail("SetFloat64: as many values as references, please");
        }
        // SAFETY: the importer's arrays.
        let (vrs, vals) = unsafe { (slice(vr, nvr), slice(values, n_values)) };
        for (r, v) in vrs.iter().zip(vals) {
            match VARIABLES.iter().find(|x| x.vr == *r).map(|x| x.role) {
                Some(Role::Input) => {
                    let limit = inst.stepper.as_ref().map_or(f64::INFINITY, |s| s.command_limit());
                    if !v.is_finite() || v.abs() > limit {
                        return inst.fail(&format!("valve_cmd: must be a finite number within ±{limit} V, not {v}"));
                    }
                    inst.u = *v;
                }
                _ => return inst.fail(&format!("SetFloat64: {r} is not the input (valve_cmd, value reference 10)")),
            }
        }
        OK
    })
}

/// # Safety
/// `vr` holds `nvr` references and `values` room for `n_values` pointers.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetString(
    p: *mut c_void,
    vr: *const u32,
    nvr: usize,
    values: *mut *const c_char,
    n_values: usize,
) -> c_int {
    with(p, |inst| {
        if nvr != n_values || (n_values > 0 && values.is_null()) {
            return inst.fail("GetString: as many values as references, please");
        }
        // SAFETY: the importer's arrays.
        let vrs = unsafe { slice(vr, nvr) };
        for (i, r) in vrs.iter().enumerate() {
            let Some(k) = [1u32, 2, 3].iter().position(|x| x == r) else {
                return inst.fail(&format!("GetString: {r} is no String variable"));
            };
            // The instance keeps the string until it is set again or freed.
            // SAFETY: i < n_values.
            unsafe { *values.add(i) = inst.texts[k].as_ptr() };
        }
        OK
    })
}

/// # Safety
/// `vr` holds `nvr` references and `values` `n_values` NUL-terminated strings.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetString(
    p: *mut c_void,
    vr: *const u32,
    nvr: usize,
    values: *const *const c_char,
    n_values: usize,
) -> c_int {
    with(p, |inst| {
        if nvr != n_values {
            return inst.fail("SetString: as many values as references, please");
        }
        if inst.stepper.is_some() {
            return inst.fail("SetString: the parameters are fixed once initialised");
        }
        // SAFETY: the importer's arrays.
        let (vrs, vals) = unsafe { (slice(vr, nvr), slice(values, n_values)) };
        for (r, s) in vrs.iter().zip(vals) {
            let Some(k) = [1u32, 2, 3].iter().position(|x| x == r) else {
                return inst.fail(&format!("SetString: {r} is no String variable"));
            };
            // SAFETY: a NUL-terminated string of the importer's.
            inst.texts[k] = if s.is_null() { CString::default() } else { unsafe { CStr::from_ptr(*s) }.to_owned() };
        }
        OK
    })
}

/// The rest of FMI 3.0's functions, which this co-simulation FMU does not offer (no model
/// exchange, scheduled execution, event mode, FMU state, derivatives, clocks or other types):
/// each answers fmi3Error. Importers look every function up when they load an FMU (FMPy
/// does), so each must be there. Declared without parameters: on the x86-64 System V ABI the
/// caller's arguments are in registers or its own stack frame, which a callee that reads none
/// leaves alone; the only pointer-returning one answers null.
macro_rules! unsupported {
    ($($name:ident),* $(,)?) => {
        $(
            #[unsafe(no_mangle)]
            pub extern "C" fn $name() -> c_int {
                ERROR
            }
        )*
    };
}

unsupported!(
    fmi3EnterEventMode,
    fmi3GetFloat32,
    fmi3GetInt8,
    fmi3GetUInt8,
    fmi3GetInt16,
    fmi3GetUInt16,
    fmi3GetInt32,
    fmi3GetUInt32,
    fmi3GetInt64,
    fmi3GetUInt64,
    fmi3GetBoolean,
    fmi3GetBinary,
    fmi3GetClock,
    fmi3SetFloat32,
    fmi3SetInt8,
    fmi3SetUInt8,
    fmi3SetInt16,
    fmi3SetUInt16,
    fmi3SetInt32,
    fmi3SetUInt32,
    fmi3SetInt64,
    fmi3SetUInt64,
    fmi3SetBoolean,
    fmi3SetBinary,
    fmi3SetClock,
    fmi3GetNumberOfVariableDependencies,
    fmi3GetVariableDependencies,
    fmi3GetFMUState,
    fmi3SetFMUState,
    fmi3FreeFMUState,
    fmi3SerializedFMUStateSize,
    fmi3SerializeFMUState,
    fmi3DeserializeFMUState,
    fmi3GetDirectionalDerivative,
    fmi3GetAdjointDerivative,
    fmi3EnterConfigurationMode,
    fmi3ExitConfigurationMode,
    fmi3GetIntervalDecimal,
    fmi3GetIntervalFraction,
    fmi3GetShiftDecimal,
    fmi3GetShiftFraction,
    fmi3SetIntervalDecimal,
    fmi3SetIntervalFraction,
    fmi3SetShiftDecimal,
    fmi3SetShiftFraction,
    fmi3EvaluateDiscreteStates,
    fmi3UpdateDiscreteStates,
    fmi3EnterContinuousTimeMode,
    fmi3CompletedIntegratorStep,
    fmi3SetTime,
    fmi3SetContinuousStates,
    fmi3GetContinuousStateDerivatives,
    fmi3GetEventIndicators,
    fmi3GetContinuousStates,
    fmi3GetNominalsOfContinuousStates,
    fmi3GetNumberOfEventIndicators,
    fmi3GetNumberOfContinuousStates,
    fmi3GetOutputDerivatives,
    fmi3ActivateModelPartition,
);

/// Model exchange and scheduled execution are not offered: no instance.
#[unsafe(no_mangle)]
pub extern "C" fn fmi3InstantiateModelExchange() -> *mut c_void {
    std::ptr::null_mut()
}

#[unsafe(no_mangle)]
pub extern "C" fn fmi3InstantiateScheduledExecution() -> *mut c_void {
    std::ptr::null_mut()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_description_lists_every_variable_once_and_each_output_in_the_structure() {
        let xml = model_description();
        let mut vrs: Vec<u32> = VARIABLES.iter().map(|v| v.vr).collect();
        vrs.dedup();
        assert_eq!(vrs.len(), VARIABLES.len(), "unique value references, in order");
        for v in VARIABLES {
            assert_eq!(xml.matches(&format!("name=\"{}\"", v.name)).count(), 1, "{}", v.name);
            if !v.unit.is_empty() {
                assert!(xml.contains(&format!("<Unit name=\"{}\">", v.unit)), "{} has its unit defined", v.unit);
            }
            let listed = xml.matches(&format!("<Output valueReference=\"{}\"/>", v.vr)).count();
            assert_eq!(listed, matches!(v.role, Role::Output(_)) as usize, "{}", v.name);
        }
        assert!(xml.contains(INSTANTIATION_TOKEN) && xml.contains(&format!("modelIdentifier=\"{MODEL_IDENTIFIER}\"")));
    }

    /// The C API driven as an importer would: its outputs are the stepping plant's samples.
    #[test]
    fn the_c_api_steps_the_plant_and_refuses_what_it_cannot_do() {
        let token = CString::new(INSTANTIATION_TOKEN).unwrap();
        let name = CString::new("test").unwrap();
        let null = std::ptr::null();
        // SAFETY: valid strings, no callbacks.
        let make = |tok: &CString| unsafe {
            fmi3InstantiateCoSimulation(
                name.as_ptr(),
                tok.as_ptr(),
                null,
                false,
                false,
                false,
                false,
                std::ptr::null(),
                0,
                std::ptr::null_mut(),
                None,
                std::ptr::null(),
            )
        };
        assert!(make(&CString::new("{another}").unwrap()).is_null(), "another build's token");
        let p = make(&token);
        assert!(!p.is_null());
        let mode = CString::new("arc").unwrap();
        let (vr_mode, vr_p_l, vr_u) = (3u32, 22u32, 10u32);
        // SAFETY: a live instance; arrays of the lengths given.
        unsafe {
            assert_eq!(fmi3SetString(p, &vr_mode, 1, &mode.as_ptr(), 1), OK);
            assert_eq!(fmi3EnterInitializationMode(p, false, 0.0, 0.0, true, 1.0), OK);
            assert_eq!(fmi3ExitInitializationMode(p), OK);
            assert_eq!(fmi3SetString(p, &vr_mode, 1, &mode.as_ptr(), 1), ERROR, "fixed once initialised");
            let (mut ev, mut term, mut early, mut last) = (false, false, false, 0.0);
            assert_eq!(
                fmi3DoStep(p, 0.0, 0.003, false, &mut ev, &mut term, &mut early, &mut last),
                ERROR,
                "not whole samples"
            );
            assert_eq!(fmi3SetFloat64(p, &vr_u, 1, &f64::NAN, 1), ERROR);
            // One second of ARC inside, in 10-ms communication steps.
            let mut s = ridelab_model::presets::case1();
            s.sim.duration = 1.0;
            let mut want = Stepper::new(&s, Commander::Builtin(Mode::Arc), false).unwrap();
            for k in 0..100 {
                assert_eq!(fmi3DoStep(p, k as f64 * 0.01, 0.01, false, &mut ev, &mut term, &mut early, &mut last), OK);
                let mut got = 0.0;
                assert_eq!(fmi3GetFloat64(p, &vr_p_l, 1, &mut got, 1), OK);
                let mut sample = None;
                for _ in 0..5 {
                    sample = want.step(0.0).unwrap();
                }
                assert_eq!(Some(got), sample.map(|x| x.pressure_load), "step {k}");
                assert!((last - (k + 1) as f64 * 0.01).abs() < 1e-12);
            }
            assert!(!term, "at the stop time, not past it");
            assert_eq!(fmi3GetFloat32(), ERROR);
            fmi3FreeInstance(p);
        }
    }
}
