"""C-source FMI 2.0 co-simulation FMUs written for the tests, independent of the project.

``build_c_fmu(tmp_path, "MassSpringDamper")`` writes the C code and modelDescription.xml,
compiles them with gcc against fmpy's FMI 2.0 headers and zips the FMU into ``tmp_path``.

MassSpringDamper: m x'' = F - c x' - k x, one classical RK4 step per fmi2DoStep (so the
sub-step count sets the accuracy); output ``n_steps`` counts the doStep calls; parameter
``fail_at`` makes fmi2DoStep return fmi2Error from that time on, ``crash_at`` makes it
crash the process (SIGSEGV) then.
FirstOrderMotor: tau w' = K u - w, updated exactly for u held over the step (ZOH).
"""

from __future__ import annotations

import subprocess
import zipfile
from pathlib import Path

import fmpy

HEADERS = Path(fmpy.__file__).parent / "c-code"

COMMON = r"""
#include <stdlib.h>
#include <string.h>
#include <math.h>
#include "fmi2Functions.h"

typedef struct { double r[NR]; int i[NI + 1]; double time; const fmi2CallbackFunctions *cb; } Model;

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String res,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging) {
    if (type != fmi2CoSimulation) return NULL;
    if (strcmp(guid, GUID) != 0) {  /* as the Reference-FMUs do: say why, return NULL */
        cb->logger(cb->componentEnvironment, name, fmi2Error, "logStatusError",
                   "Wrong GUID %s. Expected %s.", guid, GUID);
        return NULL; }
    Model *m = (Model *)calloc(1, sizeof(Model));
    m->cb = cb;
    set_defaults(m);
    return m;
}
void fmi2FreeInstance(fmi2Component c) { free(c); }
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) { return fmi2OK; }
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol, fmi2Real t, fmi2Real start, fmi2Boolean stop, fmi2Real tstop) {
    ((Model *)c)->time = start; return fmi2OK; }
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { initialize((Model *)c); return fmi2OK; }
fmi2Status fmi2Terminate(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { set_defaults((Model *)c); return fmi2OK; }
fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Model *m = (Model *)c;
    for (size_t k = 0; k < n; k++) { if (vr[k] >= NR) return fmi2Error; v[k] = m->r[vr[k]]; }
    return fmi2OK; }
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    Model *m = (Model *)c;
    for (size_t k = 0; k < n; k++) { if (vr[k] >= NR) return fmi2Error; m->r[vr[k]] = v[k]; }
    return fmi2OK; }
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
    Model *m = (Model *)c;
    for (size_t k = 0; k < n; k++) { if (vr[k] < NR || vr[k] >= NR + NI) return fmi2Error; v[k] = m->i[vr[k] - NR]; }
    return fmi2OK; }
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) { return fmi2Error; }
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) { return fmi2Error; }
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) { return fmi2Error; }
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) { return fmi2Error; }
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) { return fmi2Error; }
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { return fmi2Error; }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { return fmi2Error; }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { return fmi2Error; }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) { return fmi2Error; }
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) { return fmi2Error; }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s) { return fmi2Error; }
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
    const fmi2ValueReference z[], size_t nz, const fmi2Real dv[], fmi2Real d[]) { return fmi2Error; }
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
    const fmi2Integer order[], const fmi2Real v[]) { return fmi2Error; }
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
    const fmi2Integer order[], fmi2Real v[]) { return fmi2Error; }
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSet) {
    Model *m = (Model *)c;
    fmi2Status status = do_step(m, t, h);
    m->time = t + h;
    return status; }
fmi2Status fmi2CancelStep(fmi2Component c) { return fmi2Error; }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v) { return fmi2Discard; }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v) { return fmi2Discard; }
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v) { return fmi2Discard; }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v) { return fmi2Discard; }
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v) { return fmi2Discard; }
"""

# the model parts are plain functions placed before COMMON
MSD_MODEL = r"""
static void msd_defaults(Model *m) {
    m->r[M] = 1.0; m->r[K] = 1.0; m->r[C] = 0.0; m->r[X0] = 0.0; m->r[V0] = 0.0; m->r[F] = 0.0;
    m->r[FAIL_AT] = 1e300; m->r[CRASH_AT] = 1e300; m->i[0] = 0; }
static void msd_init(Model *m) { m->r[X] = m->r[X0]; m->r[V] = m->r[V0]; m->i[0] = 0; }
static void msd_rhs(const Model *m, double x, double v, double *dx, double *dv) {
    *dx = v; *dv = (m->r[F] - m->r[C] * v - m->r[K] * x) / m->r[M]; }
static fmi2Status msd_step(Model *m, double t, double h) {
    if (t + 0.5 * h >= m->r[FAIL_AT]) return fmi2Error;
    if (t + 0.5 * h >= m->r[CRASH_AT]) { volatile int *null = 0; *null = 1; }
    double x = m->r[X], v = m->r[V], k1x, k1v, k2x, k2v, k3x, k3v, k4x, k4v;
    msd_rhs(m, x, v, &k1x, &k1v);
    msd_rhs(m, x + 0.5 * h * k1x, v + 0.5 * h * k1v, &k2x, &k2v);
    msd_rhs(m, x + 0.5 * h * k2x, v + 0.5 * h * k2v, &k3x, &k3v);
    msd_rhs(m, x + h * k3x, v + h * k3v, &k4x, &k4v);
    m->r[X] = x + h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
    m->r[V] = v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
    m->i[0] += 1;
    return fmi2OK; }
"""

MOTOR_MODEL = r"""
static void motor_defaults(Model *m) { m->r[KM] = 1.0; m->r[TAU] = 1.0; m->r[W0] = 0.0; m->r[U] = 0.0; m->i[0] = 0; }
static void motor_init(Model *m) { m->r[W] = m->r[W0]; }
static fmi2Status motor_step(Model *m, double t, double h) {
    double a = exp(-h / m->r[TAU]);
    m->r[W] = a * m->r[W] + (1.0 - a) * m->r[KM] * m->r[U];
    m->i[0] += 1;
    return fmi2OK; }
"""

MODELS = {
    "MassSpringDamper": dict(
        guid="{8c4e810f-3df3-4a00-8276-176fa3c9f001}", nr=10, ni=1,
        enum="enum { M, K, C, X0, V0, F, X, V, FAIL_AT, CRASH_AT };", code=MSD_MODEL,
        names=("msd_defaults", "msd_init", "msd_step"),
        variables="""
    <ScalarVariable name="m" valueReference="0" causality="parameter" variability="fixed"><Real unit="kg" start="1.0"/></ScalarVariable>
    <ScalarVariable name="k" valueReference="1" causality="parameter" variability="fixed"><Real unit="N/m" start="1.0"/></ScalarVariable>
    <ScalarVariable name="c" valueReference="2" causality="parameter" variability="fixed"><Real unit="N.s/m" start="0.0"/></ScalarVariable>
    <ScalarVariable name="x0" valueReference="3" causality="parameter" variability="fixed"><Real unit="m" start="0.0"/></ScalarVariable>
    <ScalarVariable name="v0" valueReference="4" causality="parameter" variability="fixed"><Real unit="m/s" start="0.0"/></ScalarVariable>
    <ScalarVariable name="F" valueReference="5" causality="input" variability="continuous"><Real unit="N" start="0.0"/></ScalarVariable>
    <ScalarVariable name="x" valueReference="6" causality="output" variability="continuous" initial="calculated"><Real unit="m"/></ScalarVariable>
    <ScalarVariable name="v" valueReference="7" causality="output" variability="continuous" initial="calculated"><Real unit="m/s"/></ScalarVariable>
    <ScalarVariable name="fail_at" valueReference="8" causality="parameter" variability="fixed"><Real unit="s" start="1e300"/></ScalarVariable>
    <ScalarVariable name="crash_at" valueReference="9" causality="parameter" variability="fixed"><Real unit="s" start="1e300"/></ScalarVariable>
    <ScalarVariable name="n_steps" valueReference="10" causality="output" variability="discrete" initial="calculated"><Integer/></ScalarVariable>""",
        outputs=(7, 8, 11)),
    "FirstOrderMotor": dict(
        guid="{8c4e810f-3df3-4a00-8276-176fa3c9f002}", nr=5, ni=1,
        enum="enum { KM, TAU, W0, U, W };", code=MOTOR_MODEL,
        names=("motor_defaults", "motor_init", "motor_step"),
        variables="""
    <ScalarVariable name="K" valueReference="0" causality="parameter" variability="fixed"><Real unit="rad/(V.s)" start="1.0"/></ScalarVariable>
    <ScalarVariable name="tau" valueReference="1" causality="parameter" variability="fixed"><Real unit="s" start="1.0"/></ScalarVariable>
    <ScalarVariable name="w0" valueReference="2" causality="parameter" variability="fixed"><Real unit="rad/s" start="0.0"/></ScalarVariable>
    <ScalarVariable name="u" valueReference="3" causality="input" variability="continuous"><Real unit="V" start="0.0"/></ScalarVariable>
    <ScalarVariable name="w" valueReference="4" causality="output" variability="continuous" initial="calculated"><Real unit="rad/s"/></ScalarVariable>
    <ScalarVariable name="n_steps" valueReference="5" causality="output" variability="discrete" initial="calculated"><Integer/></ScalarVariable>""",
        outputs=(5, 6)),
}

UNITS = ("kg", "N/m", "N.s/m", "m", "m/s", "N", "s", "V", "rad/s", "rad/(V.s)")


def model_description(model: str) -> str:
    spec = MODELS[model]
    units = "\n".join(f'    <Unit name="{u}"/>' for u in UNITS)
    outputs = "\n".join(f'      <Unknown index="{i}"/>' for i in spec["outputs"])
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="{model}" guid="{spec['guid']}" generationTool="skyground tests" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="{model}" canHandleVariableCommunicationStepSize="true"/>
  <UnitDefinitions>
{units}
  </UnitDefinitions>
  <DefaultExperiment startTime="0.0" stopTime="1.0"/>
  <ModelVariables>{spec['variables']}
  </ModelVariables>
  <ModelStructure>
    <Outputs>
{outputs}
    </Outputs>
    <InitialUnknowns>
{outputs}
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
"""


def c_source(model: str) -> str:
    spec = MODELS[model]
    defaults, init, step = spec["names"]
    head = (f'#define GUID "{spec["guid"]}"\n#define NR {spec["nr"]}\n#define NI {spec["ni"]}\n'
            f'#include <math.h>\n#include "fmi2Functions.h"\n'
            f'typedef struct {{ double r[NR]; int i[NI + 1]; double time; const fmi2CallbackFunctions *cb; }} Model;\n'
            f'{spec["enum"]}\n{spec["code"]}\n'
            f'#define set_defaults(m) {defaults}(m)\n#define initialize(m) {init}(m)\n'
            f'#define do_step(m, t, h) {step}(m, t, h)\n')
    common = COMMON.replace('#include "fmi2Functions.h"\n', "").replace(
        "typedef struct { double r[NR]; int i[NI + 1]; double time; const fmi2CallbackFunctions *cb; } Model;\n", "")
    return head + common


def build_c_fmu(out_dir: Path, model: str, description: str | None = None) -> Path:
    """Compile ``model`` into ``out_dir/<model>.fmu`` (``description`` replaces the XML)."""
    work = Path(out_dir) / f"{model}-src"
    work.mkdir(parents=True, exist_ok=True)
    (work / f"{model}.c").write_text(c_source(model))
    library = work / f"{model}.so"
    subprocess.run(["gcc", "-shared", "-fPIC", "-O2", "-Wall", "-Wno-unused-parameter", f"-I{HEADERS}",
                    "-o", str(library), str(work / f"{model}.c"), "-lm"], check=True, capture_output=True)
    path = Path(out_dir) / f"{model}.fmu"
    with zipfile.ZipFile(path, "w") as fmu:
        fmu.writestr("modelDescription.xml", description if description is not None else model_description(model))
        fmu.write(library, f"binaries/linux64/{model}.so")
        fmu.write(work / f"{model}.c", f"sources/{model}.c")
    return path


# -- an FMI 3.0 co-simulation FMU: the first-order motor again, written against fmi3Functions.h

FMI3_IMPLEMENTED = ("fmi3GetVersion", "fmi3InstantiateCoSimulation", "fmi3FreeInstance", "fmi3SetDebugLogging",
                    "fmi3EnterInitializationMode", "fmi3ExitInitializationMode", "fmi3Terminate", "fmi3Reset",
                    "fmi3SetFloat64", "fmi3GetFloat64", "fmi3GetInt32", "fmi3DoStep")

MOTOR3_GUID = "{8c4e810f-3df3-4a00-8276-176fa3c9f003}"

MOTOR3_C = r"""
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "fmi3Functions.h"
enum { TIME, KM, TAU, W0, U, W, NR };
typedef struct { double r[NR]; int n_steps; } Motor;
const char *fmi3GetVersion(void) { return fmi3Version; }
fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token, fmi3String res, fmi3Boolean visible,
    fmi3Boolean logging, fmi3Boolean eventMode, fmi3Boolean earlyReturn, const fmi3ValueReference req[], size_t nreq,
    fmi3InstanceEnvironment env, fmi3LogMessageCallback log, fmi3IntermediateUpdateCallback update) {
    if (strcmp(token, "GUID") != 0) {
        if (log) log(env, fmi3Error, "logStatusError", "Wrong instantiationToken.");
        return NULL; }
    if (eventMode) return NULL;
    Motor *m = (Motor *)calloc(1, sizeof(Motor));
    m->r[KM] = 1.0; m->r[TAU] = 1.0;
    return m; }
void fmi3FreeInstance(fmi3Instance c) { free(c); }
fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean on, size_t n, const fmi3String cat[]) { return fmi3OK; }
fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean tolDefined, fmi3Float64 tol, fmi3Float64 start,
    fmi3Boolean stopDefined, fmi3Float64 stop) { ((Motor *)c)->r[TIME] = start; return fmi3OK; }
fmi3Status fmi3ExitInitializationMode(fmi3Instance c) { Motor *m = (Motor *)c; m->r[W] = m->r[W0]; return fmi3OK; }
fmi3Status fmi3Terminate(fmi3Instance c) { return fmi3OK; }
fmi3Status fmi3Reset(fmi3Instance c) { return fmi3Error; }
fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Float64 v[], size_t nv) {
    Motor *m = (Motor *)c;
    for (size_t k = 0; k < n; k++) { if (vr[k] == TIME || vr[k] >= NR) return fmi3Error; m->r[vr[k]] = v[k]; }
    return fmi3OK; }
fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Float64 v[], size_t nv) {
    Motor *m = (Motor *)c;
    for (size_t k = 0; k < n; k++) { if (vr[k] >= NR) return fmi3Error; v[k] = m->r[vr[k]]; }
    return fmi3OK; }
fmi3Status fmi3GetInt32(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Int32 v[], size_t nv) {
    for (size_t k = 0; k < n; k++) { if (vr[k] != NR) return fmi3Error; v[k] = ((Motor *)c)->n_steps; }
    return fmi3OK; }
fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 t, fmi3Float64 h, fmi3Boolean noSet, fmi3Boolean *event,
    fmi3Boolean *terminate, fmi3Boolean *early, fmi3Float64 *last) {
    Motor *m = (Motor *)c;
    double a = exp(-h / m->r[TAU]);
    m->r[W] = a * m->r[W] + (1.0 - a) * m->r[KM] * m->r[U];
    m->r[TIME] = t + h; m->n_steps += 1;
    *event = fmi3False; *terminate = fmi3False; *early = fmi3False; *last = t + h;
    return fmi3OK; }
""".replace('"GUID"', f'"{MOTOR3_GUID}"')

MOTOR3_XML = f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="FirstOrderMotor3" instantiationToken="{MOTOR3_GUID}" generationTool="skyground tests">
  <CoSimulation modelIdentifier="FirstOrderMotor3" canHandleVariableCommunicationStepSize="true"/>
  <UnitDefinitions>
    <Unit name="s"/><Unit name="V"/><Unit name="rad/s"/><Unit name="rad/(V.s)"/>
  </UnitDefinitions>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous" unit="s"/>
    <Float64 name="K" valueReference="1" causality="parameter" variability="fixed" start="1.0" unit="rad/(V.s)"/>
    <Float64 name="tau" valueReference="2" causality="parameter" variability="fixed" start="1.0" unit="s"/>
    <Float64 name="w0" valueReference="3" causality="parameter" variability="fixed" start="0.0" unit="rad/s"/>
    <Float64 name="u" valueReference="4" causality="input" variability="continuous" start="0.0" unit="V"/>
    <Float64 name="w" valueReference="5" causality="output" variability="continuous" unit="rad/s"/>
    <Int32 name="n_steps" valueReference="6" causality="output" variability="discrete"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="5"/>
    <Output valueReference="6"/>
    <InitialUnknown valueReference="5"/>
    <InitialUnknown valueReference="6"/>
  </ModelStructure>
</fmiModelDescription>
"""


def build_c_fmu3(out_dir: Path) -> Path:
    """Compile the FMI 3.0 motor into ``out_dir/FirstOrderMotor3.fmu``.

    fmpy binds every FMI 3.0 function at load; those the motor does not implement are
    stubs returning fmi3Error (defined apart from the header, whose prototypes they skip).
    """
    from fmpy.fmi3 import FMU3Slave
    import inspect

    model = "FirstOrderMotor3"
    work = Path(out_dir) / f"{model}-src"
    work.mkdir(parents=True, exist_ok=True)
    (work / "model.c").write_text(MOTOR3_C)
    stubs = [n for n, _ in inspect.getmembers(FMU3Slave) if n.startswith("fmi3") and n not in FMI3_IMPLEMENTED]
    (work / "stubs.c").write_text("".join(f"int {n}(void) {{ return 3; }}\n" for n in stubs))
    library = work / f"{model}.so"
    subprocess.run(["gcc", "-shared", "-fPIC", "-O2", f"-I{HEADERS}", "-o", str(library),
                    str(work / "model.c"), str(work / "stubs.c"), "-lm"], check=True, capture_output=True)
    path = Path(out_dir) / f"{model}.fmu"
    with zipfile.ZipFile(path, "w") as fmu:
        fmu.writestr("modelDescription.xml", MOTOR3_XML)
        fmu.write(library, f"binaries/x86_64-linux/{model}.so")
        fmu.write(work / "model.c", f"sources/{model}.c")
    return path


def copy_fmu(source: Path, target: Path, edit) -> Path:
    """A copy of the FMU ``source`` at ``target``, each member passed through
    ``edit(name, data)``: the bytes to keep (changed or not), or None to leave it out."""
    with zipfile.ZipFile(source) as src, zipfile.ZipFile(target, "w") as dst:
        for name in src.namelist():
            data = edit(name, src.read(name))
            if data is not None:
                dst.writestr(name, data)
    return target


def edit_description(old: str, new: str):
    """An ``edit`` for :func:`copy_fmu` replacing ``old`` by ``new`` in modelDescription.xml."""
    def edit(name: str, data: bytes) -> bytes:
        if name != "modelDescription.xml":
            return data
        assert old.encode() in data, old
        return data.replace(old.encode(), new.encode())
    return edit
