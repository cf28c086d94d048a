"""Checks the FMUs with third-party tools (run by tools/test-all.sh).

1. fmpy validate and fmutool -check: every FMU, FMI 2 and FMI 3, no
   problem reported; every packaged binary needs at most GLIBC_2.17.
2. fmpy simulate, each FMU alone: the plants under an input signal, the
   controller against the measurement recorded in a native closed-loop run
   (its u must reproduce the native u, one step later in fmpy's output grid).
3. A plain fmpy-API master (FMU2Slave, controller then plant: Gauss-Seidel)
   against `gpcmod simulate --exchange immediate`.
4. libcosimpy (libcosim's fixed-step algorithm: step all, then exchange,
   i.e. Jacobi) against `gpcmod simulate --exchange delayed`: the
   flexible link with one controller and the hydraulic arm with two.
5. The Gauss-Seidel loops of 3. through fmpy's FMU3Slave (FMI 3), and the
   libcosim loops of 4. built from `gpcmod fmu setup NAME --ssp` packages
   (their SSD valid against the SSP 1.0 schema), then the shipped example
   fmu/examples/run_ssp.py.
   Then the loops of 3. and 4. under measurement noise (AR(1), 1e-3 of
   the setpoint) and a load step of 10 % at mid-run (the run's `noise.*`
   and `disturbance.*` as the plant FMUs' noiseStd, noisePole, noiseSeed,
   loadStep, loadTime): still bit-identical.
6. Cold start: GpcMod with nothing but h set (theta0 = 0: it probes, then
   hands over to GPC) tracks FlexibleLink with 1 and 2 modes under both
   masters; two GpcMod with nothing but h and the spool's +-0.5 cm limits
   set track HydraulicArm on steps of +-0.5 rad under both masters.
7. The arm from a trusted prior (docs/fmu.md): fig4.4's set-up with
   P0 = 1e-2 on steps from rest of +-0.1 and +-2 rad under the fmpy-API
   master, bit-identical to the simulator, tracking without a joint
   further than 2.5 x the step from its setpoint.

Every comparison asserts bit-identical w, y, u (max |difference| = 0); the cold
starts assert an RMS error over the last 2 s below 5 % of the setpoint.
"""

import argparse
import csv
import json
import os
import subprocess
import sys

import numpy as np

# Every FMU trace must equal the native one bit for bit.
TOL = 0.0
GLIBC_FLOOR = (2, 17)


def set_args(sets):
    return [a for kv in sets for a in ("--set", kv)]


def native_trace(gpcmod, name, exchange, work, sets=()):
    out = os.path.join(work, f"native-{name}-{exchange}" + "".join("-" + kv for kv in sets))
    subprocess.run([gpcmod, "simulate", name, "--exchange", exchange, "--out", out, *set_args(sets)],
                   check=True, stdout=subprocess.DEVNULL)
    with open(os.path.join(out, "trace.csv"), newline="") as f:
        rows = list(csv.DictReader(f))
    return rows


def setup_of(gpcmod, name, sets=()):
    p = subprocess.run([gpcmod, "fmu", "setup", name, *set_args(sets)], check=True,
                       capture_output=True, text=True)
    return json.loads(p.stdout)


def col(rows, name, loop, loops):
    key = name if loops == 1 else f"{name}_{loop + 1}"
    return np.array([float(r[key]) for r in rows])


def check(label, deviation):
    status = "ok, bit-identical" if deviation <= TOL else "FAIL"
    print(f"  {label}: max |difference| = {deviation:.3e} [{status}]")
    if deviation > TOL:
        raise SystemExit(f"{label}: deviation {deviation:.3e} > {TOL}")


MODELS = ["GpcMod", "FlexibleLink", "HydraulicArm"]


def all_fmus(fmus):
    """The FMI 2 FMUs in `fmus`, the FMI 3 ones in `fmus`/fmi3."""
    return [os.path.join(fmus, f"{m}.fmu") for m in MODELS] + \
        [os.path.join(fmus, "fmi3", f"{m}.fmu") for m in MODELS]


def validate(fmus):
    """fmpy validate and fmutool -check (fmu-manipulation-toolbox): no
    problem on any FMU, FMI 2 and FMI 3."""
    from fmpy.validation import validate_fmu
    fmutool = os.path.join(os.path.dirname(sys.executable), "fmutool")
    print("fmpy validate, fmutool -check")
    for path in all_fmus(fmus):
        label = os.path.relpath(path, fmus)
        problems = validate_fmu(path)
        p = subprocess.run([fmutool, "-input", path, "-check"], capture_output=True, text=True)
        errors = [line for line in p.stdout.splitlines() if line.startswith("ERROR")]
        print(f"  {label}: fmpy {len(problems)} problems, fmutool exit {p.returncode} ({len(errors)} errors)")
        for line in problems + errors:
            print(f"    {line}")
        if problems or p.returncode != 0:
            raise SystemExit(f"{label} does not validate")


def glibc(fmus, dev_library):
    """Every packaged binary needs at most GLIBC_2.17 (tools/glibc_floor.py).
    The development build, linked against this machine's glibc, shows the
    check refusing what it should."""
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    import glibc_floor
    floor = ".".join(map(str, GLIBC_FLOOR))
    print(f"glibc floor {floor}")
    too_new = glibc_floor.check(all_fmus(fmus), GLIBC_FLOOR)
    if too_new:
        raise SystemExit(f"needs a glibc newer than {floor}: {', '.join(too_new)}")
    if dev_library and os.path.exists(dev_library):
        with open(dev_library, "rb") as f:
            v = glibc_floor.glibc_version(f.read())
        verdict = "refused" if v > GLIBC_FLOOR else "within the floor too"
        print(f"  (development build {dev_library}: GLIBC_{glibc_floor.text(v)}, {verdict})")


def documentation_example(fmus):
    """The example loops in documentation/index.html (FMI 2 and FMI 3) run
    as printed."""
    import html
    import re
    import zipfile
    for folder in [fmus, os.path.join(fmus, "fmi3")]:
        print(f"documentation example loop ({os.path.relpath(folder, fmus)})")
        page = zipfile.ZipFile(os.path.join(folder, "GpcMod.fmu")).read("documentation/index.html").decode()
        code = html.unescape(re.search(r"<pre>\n(.*?)</pre>", page, re.S).group(1))
        here = os.getcwd()
        os.chdir(folder)
        try:
            exec(compile(code, "GpcMod documentation", "exec"), {})
        finally:
            os.chdir(here)


def simulate_alone(gpcmod, fmus, work):
    from fmpy import simulate_fmu
    print("fmpy simulate, each FMU alone")
    t = np.arange(0, 2.0 + 1e-9, 0.01)
    tau = np.zeros(len(t), dtype=[("time", float), ("tau", float)])
    tau["time"] = t
    tau["tau"] = np.where(t < 0.5, 0.05, -0.05)
    r = simulate_fmu(os.path.join(fmus, "FlexibleLink.fmu"), stop_time=2.0, output_interval=0.01,
                     input=tau, output=["y_tip", "theta"])
    assert np.all(np.isfinite(r["y_tip"])) and abs(r["theta"][-1]) > 1e-3, "FlexibleLink did not move"
    print(f"  FlexibleLink.fmu: {len(r)} rows, theta(2 s) = {r['theta'][-1]:.4f} rad")

    t = np.arange(0, 1.0 + 1e-9, 0.005)
    xv = np.zeros(len(t), dtype=[("time", float), ("xv1", float), ("xv2", float)])
    xv["time"] = t
    xv["xv1"] = 0.001
    xv["xv2"] = -0.001
    r = simulate_fmu(os.path.join(fmus, "HydraulicArm.fmu"), stop_time=1.0, output_interval=0.005,
                     input=xv, output=["theta1", "theta2", "p1_in", "p1_out"])
    assert r["theta1"][-1] > 0 > r["theta2"][-1], "HydraulicArm joints did not follow the spool signs"
    print(f"  HydraulicArm.fmu: {len(r)} rows, theta1(1 s) = {r['theta1'][-1]:.4f} rad, theta2(1 s) = {r['theta2'][-1]:.4f} rad")

    # The controller against a recorded measurement: the native run's y.
    name = "fig6.12-A"
    rows = native_trace(gpcmod, name, "immediate", work)
    setup = setup_of(gpcmod, name)
    ctrl = setup["instances"][0]
    h = setup["step"]
    n = len(rows)
    sig = np.zeros(n, dtype=[("time", float), ("w", float), ("y", float)])
    sig["time"] = [float(r["t"]) for r in rows]
    sig["w"] = col(rows, "w", 0, 1)
    sig["y"] = col(rows, "y", 0, 1)
    r = simulate_fmu(os.path.join(fmus, "GpcMod.fmu"), stop_time=(n - 1) * h, output_interval=h,
                     input=sig, start_values=dict(ctrl["parameters"]), output=["u", "order"])
    u_native = col(rows, "u", 0, 1)
    # fmpy records the outputs after each step: row k+1 holds u(t_k).
    check(f"GpcMod.fmu against the measurement of {name}", float(np.max(np.abs(r["u"][1:] - u_native[:-1]))))


def fmi3_slave_class():
    """fmpy's FMU3Slave with the FMI 2 names the masters below call."""
    from fmpy.fmi3 import FMU3Slave

    class Slave3(FMU3Slave):
        def getReal(self, vr):
            return self.getFloat64(vr)

        def setReal(self, vr, values):
            self.setFloat64(vr, values)

        def getInteger(self, vr):
            return self.getInt32(vr)

        def doStep(self, currentCommunicationPoint, communicationStepSize):
            return super().doStep(currentCommunicationPoint, communicationStepSize)
    return Slave3


def fmi3_parameters(parameters, variables):
    """The setup's (name, value) pairs with theta0[i] gathered into the
    FMI 3 array theta0 (the rest at its start values)."""
    out, arrays = [], {}
    for name, value in parameters:
        if "[" in name and name.split("[")[0] in variables:
            base, index = name[:-1].split("[")
            if base not in arrays:
                arrays[base] = [float(x) for x in str(variables[base].start).split()]
                out.append((base, arrays[base]))
            arrays[base][int(index) - 1] = value
        else:
            out.append((name, value))
    return out


def load_slaves(fmus, setup, work, fmi=2):
    """Instances of `setup` from the FMI 2 FMUs in `fmus` (or the FMI 3 ones
    in `fmus`/fmi3), parameters set, initialised."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    slaves = {}
    for inst in setup["instances"]:
        path = os.path.join(fmus, *(["fmi3"] if fmi == 3 else []), inst["model"] + ".fmu")
        md = read_model_description(path)
        unzip = extract(path, unzipdir=os.path.join(work, f"unzip{fmi}-" + inst["name"]))
        cls = fmi3_slave_class() if fmi == 3 else FMU2Slave
        s = cls(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
                instanceName=inst["name"])
        vrs = {v.name: v for v in md.modelVariables}
        s.instantiate()
        if fmi == 3:
            s.enterInitializationMode(startTime=0.0)
            params = fmi3_parameters(inst["parameters"], vrs)
        else:
            s.setupExperiment(startTime=0.0)
            s.enterInitializationMode()
            params = inst["parameters"]
        for pname, value in params:
            v = vrs[pname]
            values = value if isinstance(value, list) else [value]
            if v.type in ("Real", "Float64"):
                s.setReal([v.valueReference], values)
            elif v.type == "Boolean":
                s.setBoolean([v.valueReference], [x != 0 for x in values])
            elif v.type == "Int32":
                s.setInt32([v.valueReference], [int(x) for x in values])
            else:
                s.setInteger([v.valueReference], [int(x) for x in values])
        s.exitInitializationMode()
        slaves[inst["name"]] = (s, {k: v.valueReference for k, v in vrs.items()})
    return slaves


def fmpy_master(gpcmod, fmus, work, name, fmi=2, sets=()):
    label = f"{name} {' '.join(sets)}".strip()
    print(f"fmpy-API master (Gauss-Seidel, FMI {fmi}), {label}")
    dev = fmpy_loop(gpcmod, fmus, work, name, fmi, sets)[0]
    check(f"{label}: fmpy FMI {fmi} master vs gpcmod simulate (immediate)", dev)


def fmpy_loop(gpcmod, fmus, work, name, fmi=2, sets=()):
    """`name`'s FMUs (with `sets`) in the fmpy-API master: the largest
    deviation from `gpcmod simulate`'s trace, the setpoints and the
    measurements per loop, and the step."""
    setup = setup_of(gpcmod, name, sets)
    rows = native_trace(gpcmod, name, "immediate", work, sets)
    slaves = load_slaves(fmus, setup, work, fmi)
    plant, pvr = slaves["plant"]
    ctrls = [c for c in setup["instances"] if c["model"] == "GpcMod"]
    wires = [(c["name"], next(x for x in setup["connections"] if x["from"] == c["name"])["input"],
              next(x for x in setup["connections"] if x["to"] == c["name"])["output"]) for c in ctrls]
    loops = len(ctrls)
    h = setup["step"]
    w = [col(rows, "w", i, loops) for i in range(loops)]
    dev = 0.0
    ys = [[] for _ in range(loops)]
    for k in range(len(rows)):
        t = k * h
        for i, (cname, pin, pout) in enumerate(wires):
            c, cvr = slaves[cname]
            y = plant.getReal([pvr[pout]])[0]
            ys[i].append(y)
            c.setReal([cvr["w"], cvr["y"]], [w[i][k], y])
            c.doStep(currentCommunicationPoint=t, communicationStepSize=h)
            u = c.getReal([cvr["u"]])[0]
            plant.setReal([pvr[pin]], [u])
            dev = max(dev, abs(y - col(rows[k:k + 1], "y", i, loops)[0]), abs(u - col(rows[k:k + 1], "u", i, loops)[0]))
        plant.doStep(currentCommunicationPoint=t, communicationStepSize=h)
    for s, _ in slaves.values():
        s.terminate()
        s.freeInstance()
    return dev, w, [np.array(y) for y in ys], h


def arm_trusted_prior(gpcmod, fmus, work):
    """docs/fmu.md's recipe for the arm: the plant family's model in theta0
    trusted (P0 = 1e-2) with the thesis's tuning (fig4.4's set-up), on
    steps from rest of +A / -A, A = 0.1 and 2 rad, under the fmpy-API
    master (Gauss-Seidel): bit-identical to the simulator, every joint
    within 5 % RMS of its step over the last 2 s and never further than
    2.5 x the step from its setpoint. Exits non-zero otherwise."""
    print("arm from a trusted prior (docs/fmu.md): fig4.4's set-up with P0 = 1e-2, fmpy-API master")
    for a in (0.1, 2.0):
        sets = ("estimator.p0=1e-2", "setpoint1.kind=step", f"setpoint1.amplitude={a}",
                "setpoint2.kind=step", f"setpoint2.amplitude={-a}")
        dev, w, ys, h = fmpy_loop(gpcmod, fmus, work, "fig4.4", 2, sets)
        check(f"arm from a trusted prior, steps of +-{a} rad: fmpy master vs gpcmod simulate", dev)
        rms = [rms_last_2s(wi, yi, h) for wi, yi in zip(w, ys)]
        swing = [float(np.max(np.abs(wi - yi))) for wi, yi in zip(w, ys)]
        print(f"  RMS error (last 2 s) {rms[0]:.2e}, {rms[1]:.2e} rad; largest |w - y| {swing[0]:.3f}, {swing[1]:.3f} rad")
        if not all(r < 0.05 * a for r in rms) or not all(s_ <= 2.5 * a for s_ in swing):
            raise SystemExit(f"arm from a trusted prior at +-{a}: RMS {rms}, swings {swing}")


def libcosim_observed(ex, index, vrs):
    """`ex` with an override manipulator and a last-value observer."""
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    manip = CosimManipulator.create_override()
    ex.add_manipulator(manip)
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    return ex, index, vrs, manip, obs


def libcosim_from_ssp(fmus, setup, ssp):
    """The libcosim execution of the SSP package `ssp` (its FMUs, connections
    and parameter values), stepped at the setup's step."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from fmpy import read_model_description
    # SSD parameters libcosim cannot apply are only logged as warnings.
    log_output_level(CosimLogLevel.WARNING)
    ex = CosimExecution.from_ssp_file(os.path.abspath(ssp), step_size=int(round(setup["step"] * 1e9)))
    log_output_level(CosimLogLevel.ERROR)
    index = {i["name"]: ex.slave_index_from_instance_name(i["name"]) for i in setup["instances"]}
    vrs = {}
    for inst in setup["instances"]:
        md = read_model_description(os.path.join(fmus, inst["model"] + ".fmu"))
        vrs[inst["name"]] = {v.name: v.valueReference for v in md.modelVariables}
    return libcosim_observed(ex, index, vrs)


def libcosim_execution(fmus, setup):
    """A libcosim execution of `setup`'s instances, parameters and connections,
    with an override manipulator and a last-value observer."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimSlave import CosimLocalSlave
    from fmpy import read_model_description
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    log_output_level(CosimLogLevel.ERROR)
    ex = CosimExecution.from_step_size(step_size=int(round(setup["step"] * 1e9)))
    index, vrs, types = {}, {}, {}
    for inst in setup["instances"]:
        path = os.path.abspath(os.path.join(fmus, inst["model"] + ".fmu"))
        md = read_model_description(path)
        vrs[inst["name"]] = {v.name: v.valueReference for v in md.modelVariables}
        types[inst["name"]] = {v.name: v.type for v in md.modelVariables}
        index[inst["name"]] = ex.add_local_slave(CosimLocalSlave(fmu_path=path, instance_name=inst["name"]))
        for pname, value in inst["parameters"]:
            i, vr, ty = index[inst["name"]], vrs[inst["name"]][pname], types[inst["name"]][pname]
            if ty == "Real":
                ok = ex.real_initial_value(i, vr, float(value))
            elif ty == "Boolean":
                ok = ex.boolean_initial_value(i, vr, value != 0)
            else:
                ok = ex.integer_initial_value(i, vr, int(value))
            assert ok, f"libcosim refused {inst['name']}.{pname} = {value}"
    for c in setup["connections"]:
        ex.connect_real_variables(index[c["from"]], vrs[c["from"]][c["output"]], index[c["to"]], vrs[c["to"]][c["input"]])
    return libcosim_observed(ex, index, vrs)


def write_ssp(gpcmod, name, work):
    """`gpcmod fmu setup NAME --ssp`, its SSD validated against the SSP 1.0
    schema (the copy fmpy ships, fmpy/ssp/schema)."""
    import zipfile
    import fmpy
    from lxml import etree
    ssp = os.path.join(work, f"{name}.ssp")
    subprocess.run([gpcmod, "fmu", "setup", name, "--ssp", ssp], check=True, stdout=subprocess.DEVNULL)
    schema_dir = os.path.join(os.path.dirname(fmpy.__file__), "ssp", "schema")
    schema = etree.XMLSchema(etree.parse(os.path.join(schema_dir, "SystemStructureDescription.xsd")))
    with zipfile.ZipFile(ssp) as z:
        ssd = etree.fromstring(z.read("SystemStructure.ssd"))
    if not schema.validate(ssd):
        raise SystemExit(f"{ssp}: SystemStructure.ssd is not valid SSP 1.0: {schema.error_log}")
    print(f"  {os.path.basename(ssp)}: SystemStructure.ssd valid against the SSP 1.0 schema")
    return ssp


def libcosim_master(gpcmod, fmus, work, name, ssp=False, sets=()):
    how = "from the SSP package" if ssp else "wired by hand"
    label = f"{name} {' '.join(sets)}".strip()
    print(f"libcosimpy master (step all, then exchange), {label}, {how}")
    setup = setup_of(gpcmod, name, sets)
    rows = native_trace(gpcmod, name, "delayed", work, sets)
    if ssp:
        ex, index, vrs, manip, obs = libcosim_from_ssp(fmus, setup, write_ssp(gpcmod, name, work))
    else:
        ex, index, vrs, manip, obs = libcosim_execution(fmus, setup)
    ctrls = [c["name"] for c in setup["instances"] if c["model"] == "GpcMod"]
    loops = len(ctrls)
    w = [col(rows, "w", i, loops) for i in range(loops)]
    y_native = [col(rows, "y", i, loops) for i in range(loops)]
    u_native = [col(rows, "u", i, loops) for i in range(loops)]
    dev = 0.0
    for k in range(len(rows)):
        for i, cname in enumerate(ctrls):
            manip.slave_real_values(index[cname], [vrs[cname]["w"]], [float(w[i][k])])
        assert ex.step(), f"libcosim step {k} failed"
        for i, cname in enumerate(ctrls):
            # After step k the controller has sampled y(t_k) (libcosim
            # transfers the plant's new output before the next step) and
            # output u(t_k), which the plant applies over the next step.
            y, u = obs.last_real_values(index[cname], [vrs[cname]["y"], vrs[cname]["u"]])
            dev = max(dev, abs(u - u_native[i][k]), abs(y - y_native[i][k]))
    check(f"{label}: libcosim ({how}) vs gpcmod simulate (delayed)", dev)
    if ssp and name == "fig6.12-A":
        # The shipped example's README line, second half.
        example = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "fmu", "examples", "run_ssp.py")
        p = subprocess.run([sys.executable, example, os.path.join(work, f"{name}.ssp")],
                           check=True, capture_output=True, text=True)
        print(f"  fmu/examples/run_ssp.py: {p.stdout.strip()}")


def link_loop_from_nothing(modes):
    """GpcMod with nothing but h set, around FlexibleLink with `modes` modes."""
    return {
        "step": 0.01,
        "instances": [
            {"name": "controller", "model": "GpcMod", "parameters": [["h", 0.01]]},
            {"name": "plant", "model": "FlexibleLink", "parameters": [["modes", modes]]},
        ],
        "connections": [
            {"from": "controller", "output": "u", "to": "plant", "input": "tau"},
            {"from": "plant", "output": "y_tip", "to": "controller", "input": "y"},
        ],
    }


COLD_SECONDS = 20.0


def square(t):
    """The scenarios' setpoint: +1 for 5 s, -1 for 5 s."""
    return 1.0 if (t / 10.0 + 1e-9) % 1.0 < 0.5 else -1.0


def rms_last_2s(w, y, h):
    n = int(round(2.0 / h))
    e = np.array(w[-n:]) - np.array(y[-n:])
    return float(np.sqrt(np.mean(e * e)))


COLD_NOISE = 1e-2


def fmpy_cold_loop(fmus, setup, work, noise_std=0.0, seed=1):
    """Runs `setup` (controller and plant) under the fmpy-API master for
    COLD_SECONDS; the controller sees the plant's output plus white
    Gaussian noise of `noise_std`. Returns the setpoints, the true outputs,
    the controller's phases and its final order."""
    h = setup["step"]
    steps = int(round(COLD_SECONDS / h))
    slaves = load_slaves(fmus, setup, work)
    (c, cvr), (p, pvr) = slaves["controller"], slaves["plant"]
    rng = np.random.default_rng(seed)
    w, y, phase = [], [], []
    for k in range(steps):
        t = k * h
        yk = p.getReal([pvr["y_tip"]])[0]
        measured = yk + noise_std * rng.standard_normal() if noise_std > 0 else yk
        c.setReal([cvr["w"], cvr["y"]], [square(t), measured])
        c.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        p.setReal([pvr["tau"]], c.getReal([cvr["u"]]))
        p.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        w.append(square(t))
        y.append(yk)
        phase.append(c.getInteger([cvr["phase"]])[0])
    order = c.getInteger([cvr["order"]])[0]
    for s, _ in slaves.values():
        s.terminate()
        s.freeInstance()
    return w, y, phase, order


def cold_start(fmus, work):
    """GpcMod from its defaults (theta0 = 0) tracks the flexible link under
    the fmpy-API master (Gauss-Seidel) and libcosim (Jacobi): RMS error over
    the last 2 s below 5 % of the unit square wave; under fmpy also with
    the measurement noisy (COLD_NOISE, 1 % of the step), judged on the true
    output."""
    print(f"cold start: GpcMod with only h set around FlexibleLink, square wave, {COLD_SECONDS:.0f} s")
    for modes in [1, 2]:
        setup = link_loop_from_nothing(modes)
        h = setup["step"]
        steps = int(round(COLD_SECONDS / h))
        for noise in [0.0, COLD_NOISE]:
            w, y, phase, order = fmpy_cold_loop(
                fmus, setup, os.path.join(work, f"cold-{modes}-{noise:g}"), noise)
            rms = rms_last_2s(w, y, h)
            handover = phase.index(1) * h if 1 in phase else None
            label = f"fmpy, {modes} mode(s), measurement noise {noise:g}"
            print(f"  {label}: probing until {handover} s, final order {order}, RMS error (last 2 s) = {rms:.2e}")
            if not (rms < 0.05 and np.all(np.isfinite(y))):
                raise SystemExit(f"cold start, {label}: RMS {rms:.3e} >= 0.05")

        ex, index, vrs, manip, obs = libcosim_execution(fmus, setup)
        ci, cv = index["controller"], vrs["controller"]
        w, y = [], []
        for k in range(steps):
            manip.slave_real_values(ci, [cv["w"]], [square(k * h)])
            assert ex.step(), f"libcosim step {k} failed"
            w.append(square(k * h))
            y.append(obs.last_real_values(ci, [cv["y"]])[0])
        rms = rms_last_2s(w, y, h)
        print(f"  libcosim, {modes} mode(s): RMS error (last 2 s) = {rms:.2e}")
        if not (rms < 0.05 and np.all(np.isfinite(y))):
            raise SystemExit(f"cold start, libcosim, {modes} mode(s): RMS {rms:.3e} >= 0.05")


def arm_loop_from_nothing():
    """Two GpcMod with nothing but h and the valve's limits set, around
    HydraulicArm. The arm takes its spool command in cm (inputScale 0.01,
    the thesis's unit), so that the controllers' +-0.5 are the spool's
    +-0.5 cm travel."""
    h = 0.005
    limits = [["h", h], ["uMin", -0.5], ["uMax", 0.5]]
    return {
        "step": h,
        "instances": [
            {"name": "controller1", "model": "GpcMod", "parameters": limits},
            {"name": "controller2", "model": "GpcMod", "parameters": limits},
            {"name": "plant", "model": "HydraulicArm", "parameters": [["inputScale", 0.01]]},
        ],
        "connections": [
            {"from": "controller1", "output": "u", "to": "plant", "input": "xv1"},
            {"from": "plant", "output": "theta1", "to": "controller1", "input": "y"},
            {"from": "controller2", "output": "u", "to": "plant", "input": "xv2"},
            {"from": "plant", "output": "theta2", "to": "controller2", "input": "y"},
        ],
    }


SENSOR_NOISE = ["noise.std=1e-3", "noise.relative=true", "noise.seed=3", "noise.pole=0.9",
                "disturbance.step=0.1"]
ARM_SECONDS = 10.0
ARM_STEPS = {"controller1": 0.5, "controller2": -0.5}


def arm_cold_start(fmus, work):
    """Two GpcMod from their defaults (theta0 = 0; only h and the valve's
    +-0.5 limits) on steps of +-0.5 rad at the hydraulic arm's joints, under
    the fmpy-API master (Gauss-Seidel) and libcosim (Jacobi): the RMS error
    over the last 2 s against 5 % of the step. Exits non-zero above it."""
    print(f"cold start: two GpcMod with only h and uMin/uMax set around HydraulicArm, steps of +-0.5 rad, {ARM_SECONDS:.0f} s")
    setup = arm_loop_from_nothing()
    h = setup["step"]
    steps = int(round(ARM_SECONDS / h))
    bound = 0.05 * 0.5
    slaves = load_slaves(fmus, setup, os.path.join(work, "cold-arm"))
    (p, pv) = slaves["plant"]
    ctrls = {n: slaves[n] for n in ARM_STEPS}
    ys = {n: [] for n in ARM_STEPS}
    for k in range(steps):
        t = k * h
        th = dict(zip(ARM_STEPS, p.getReal([pv["theta1"], pv["theta2"]])))
        for n, (c, cv) in ctrls.items():
            c.setReal([cv["w"], cv["y"]], [ARM_STEPS[n], th[n]])
            c.doStep(currentCommunicationPoint=t, communicationStepSize=h)
            ys[n].append(th[n])
        p.setReal([pv["xv1"], pv["xv2"]], [ctrls[n][0].getReal([ctrls[n][1]["u"]])[0] for n in ARM_STEPS])
        p.doStep(currentCommunicationPoint=t, communicationStepSize=h)
    orders = [c.getInteger([cv["order"]])[0] for c, cv in ctrls.values()]
    for s_, _ in slaves.values():
        s_.terminate()
        s_.freeInstance()
    rms = [rms_last_2s([ARM_STEPS[n]] * steps, ys[n], h) for n in ARM_STEPS]
    print(f"  fmpy: final orders {orders}, RMS error (last 2 s) = {rms[0]:.2e}, {rms[1]:.2e} rad")
    if not all(r < bound for r in rms):
        raise SystemExit(f"arm cold start, fmpy: RMS {rms} not below {bound}")

    ex, index, vrs, manip, obs = libcosim_execution(fmus, setup)
    ys = {n: [] for n in ARM_STEPS}
    for k in range(steps):
        for n in ARM_STEPS:
            manip.slave_real_values(index[n], [vrs[n]["w"]], [ARM_STEPS[n]])
        assert ex.step(), f"libcosim step {k} failed"
        for n in ARM_STEPS:
            ys[n].append(obs.last_real_values(index[n], [vrs[n]["y"]])[0])
    rms = [rms_last_2s([ARM_STEPS[n]] * steps, ys[n], h) for n in ARM_STEPS]
    print(f"  libcosim: RMS error (last 2 s) = {rms[0]:.2e}, {rms[1]:.2e} rad")
    if not all(r < bound and np.all(np.isfinite(ys[n])) for r, n in zip(rms, ARM_STEPS)):
        raise SystemExit(f"arm cold start, libcosim: RMS {rms} not below {bound}")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--gpcmod", default="target/release/gpcmod")
    ap.add_argument("--fmus", default="target/fmu")
    ap.add_argument("--work", default="target/fmu-check")
    ap.add_argument("--dev-library", default="target/release/libgpcmod.so",
                    help="the development build, to show the glibc check refusing it")
    ap.add_argument("--arm-cold-start", type=float, metavar="SECONDS",
                    help="run only the hydraulic arm's cold start, over SECONDS instead of 10")
    a = ap.parse_args()
    a.work = os.path.abspath(a.work)
    a.fmus = os.path.abspath(a.fmus)
    os.makedirs(a.work, exist_ok=True)
    if a.arm_cold_start is not None:
        global ARM_SECONDS
        ARM_SECONDS = a.arm_cold_start
        arm_cold_start(a.fmus, a.work)
        return 0
    validate(a.fmus)
    glibc(a.fmus, a.dev_library)
    documentation_example(a.fmus)
    simulate_alone(a.gpcmod, a.fmus, a.work)
    fmpy_master(a.gpcmod, a.fmus, a.work, "fig6.12-A")
    fmpy_master(a.gpcmod, a.fmus, a.work, "fig6.18-A")
    libcosim_master(a.gpcmod, a.fmus, a.work, "fig6.12-A")
    libcosim_master(a.gpcmod, a.fmus, a.work, "fig6.18-A")
    fmpy_master(a.gpcmod, a.fmus, a.work, "fig6.12-A", fmi=3)
    fmpy_master(a.gpcmod, a.fmus, a.work, "fig6.18-A", fmi=3)
    libcosim_master(a.gpcmod, a.fmus, a.work, "fig6.12-A", ssp=True)
    libcosim_master(a.gpcmod, a.fmus, a.work, "fig6.18-A", ssp=True)
    # The run's measurement noise and load step as the plant FMUs' own: the
    # same noise sample for sample, so the traces stay equal. A folder of their
    # own: fmpy keeps the binaries it unzipped for the loops above loaded,
    # and unzipping over a loaded binary crashes the process.
    noisy = os.path.join(a.work, "sensor-noise")
    os.makedirs(noisy, exist_ok=True)
    for name in ["fig6.12-A", "fig6.18-A"]:
        fmpy_master(a.gpcmod, a.fmus, noisy, name, sets=SENSOR_NOISE)
        libcosim_master(a.gpcmod, a.fmus, noisy, name, sets=SENSOR_NOISE)
    cold_start(a.fmus, a.work)
    arm_cold_start(a.fmus, a.work)
    arm_trusted_prior(a.gpcmod, a.fmus, a.work)
    print("all FMU checks passed")


if __name__ == "__main__":
    sys.exit(main())
