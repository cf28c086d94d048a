"""Runs an SSP package of gpcmod's FMUs in libcosim (libcosimpy) on its own:
the parameters, connections and step come from SystemStructure.ssd; the
setpoint w stays at its t = 0 value, so the run is a step response.

    .venv/bin/python fmu/examples/run_ssp.py LOOP.ssp [SECONDS]

Prints the controller's y and u at the end, the order MOD ended at, and
the RMS tracking error over the last 2 s.
"""

import math
import os
import sys
import xml.etree.ElementTree as ET
import zipfile

from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver

SSD = "{http://ssp-standard.org/SSP1/SystemStructureDescription}"
OSP = "{http://opensimulationplatform.com/SSP/OSPAnnotations}"


def main():
    ssp = os.path.abspath(sys.argv[1])
    with zipfile.ZipFile(ssp) as z:
        ssd = ET.fromstring(z.read("SystemStructure.ssd"))
    experiment = ssd.find(f"{SSD}DefaultExperiment")
    step = float(experiment.find(f".//{OSP}FixedStepAlgorithm").get("baseStepSize"))
    seconds = float(sys.argv[2]) if len(sys.argv) > 2 else float(experiment.get("stopTime"))
    controller = next(c for c in ssd.iter(f"{SSD}Component") if c.get("source").endswith("GpcMod.fmu"))
    name = controller.get("name")
    w = next(float(p[0].get("value")) for p in controller.iter() if p.get("name") == "w")

    log_output_level(CosimLogLevel.ERROR)
    ex = CosimExecution.from_ssp_file(ssp, step_size=int(round(step * 1e9)))
    index = ex.slave_index_from_instance_name(name)
    variables = {v.name.decode(): v.reference for v in ex.slave_variables(index)}
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    steps = int(round(seconds / step))
    tail = int(round(2.0 / step))
    sq = []
    for k in range(steps):
        if not ex.step():
            raise SystemExit(f"libcosim step {k} failed")
        y, u = obs.last_real_values(index, [variables["y"], variables["u"]])
        if k >= steps - tail:
            sq.append((w - y) ** 2)
    order = obs.last_integer_values(index, [variables["order"]])[0]
    rms = math.sqrt(sum(sq) / len(sq))
    print(f"{os.path.basename(ssp)}: {seconds:g} s at step {step:g} s in libcosim; "
          f"w = {w:g}, y = {y:.6f}, u = {u:.6f}, order {order}, RMS error (last 2 s) = {rms:.2e}")


if __name__ == "__main__":
    sys.exit(main())
