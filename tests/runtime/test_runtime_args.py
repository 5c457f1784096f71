"""dcc_parse_args: the hest-style command line of generated executables (reference 5.8).

runtime/tests/args_tool.c declares inputs niter (int, 10), eps (real, 0.5),
pos (vec3, 1 2 3), flag (bool, false), label (string, "abc"), vol (image,
required) and iso (real, required), prints the parsed values and exits 0,
10 after -h, 2 on an error. ARGS_VARIANT selects one output ("one"), two
("many"), or extra int inputs n and l that shadow -n and -l ("shadow").
"""

import pytest

REQUIRED = ["-vol", "v.nrrd", "-iso", "0.5"]


def parse(builds, run, args, variant="one", config="float"):
    proc = run(builds.exe("args_tool", config), *args, env={"ARGS_VARIANT": variant})
    values = {}
    for line in proc.stdout.splitlines() if proc.returncode == 0 else []:
        key, *rest = line.split()
        values[key] = rest if key in ("limit", "output") else rest[:-2]
        if key not in ("limit", "output"):
            values[key + ".set"] = rest[-1]
    return proc, values


def error_line(proc):
    assert proc.returncode == 2 and proc.stdout == ""
    lines = proc.stderr.splitlines()
    assert len(lines) == 1, proc.stderr
    return lines[0]


def test_help_lists_inputs_types_help_and_defaults(builds, run):
    proc, _ = parse(builds, run, ["-h"])
    assert proc.returncode == 10
    out = proc.stdout
    assert (
        out.startswith("usage: args_tool [options]")
        and "Test program for dcc_parse_args." in out
    )
    for line in [
        "-niter <int>",
        "number of iterations (default: 10)",
        "-eps <real>",
        "step size (default: 0.5)",
        "-pos <vec3>",
        "start position (default: 1 2 3)",
        "-flag <bool>",
        "(default: false)",
        "-label <string>",
        '(default: "abc")',
        "-vol <image(3)[]>",
        "input volume (required)",
        "-iso <real>",
        "isovalue to extract (required)",
        "-o,--output FILE",
        '(default: "out.nrrd")',
        "-l,--limit N",
        "-n,--nworkers N",
        "-v,--verbose",
        "-t,--timing",
        "-print FILE",
        "-h,--help",
    ]:
        assert line in out, line


def test_help_with_several_outputs(builds, run):
    proc, _ = parse(builds, run, ["--help"], variant="many")
    assert proc.returncode == 10
    assert (
        "-o-a,--output-a FILE" in proc.stdout and "-o-b,--output-b FILE" in proc.stdout
    )
    assert "-o,--output" not in proc.stdout


def test_defaults_and_required(builds, run, precision):
    proc, v = parse(builds, run, REQUIRED, config=precision)
    assert proc.returncode == 0, proc.stderr
    assert v["niter"] == ["10"] and v["eps"] == ["0.5"] and v["pos"] == ["1", "2", "3"]
    assert v["flag"] == ["false"] and v["label"] == ["abc"] and v["vol"] == ["v.nrrd"]
    assert v["niter.set"] == "0" and v["vol.set"] == "1" and v["iso.set"] == "1"
    assert v["limit"] == [
        "0",
        "nworkers",
        "0",
        "verbose",
        "0",
        "timing",
        "0",
        "print",
        "(null)",
    ]
    assert v["output"] == ["out", "out.nrrd"]


def test_all_values_and_run_options(builds, run, precision):
    args = [
        "-niter",
        "-7",
        "--eps",
        "0.1",
        "-pos",
        "-1",
        "-2.5",
        "3e2",
        "-flag",
        "true",
        "-label",
        "hi there",
        *REQUIRED,
        "-o",
        "res.nrrd",
        "-l",
        "25",
        "-n",
        "3",
        "-v",
        "-t",
        "-print",
        "p.txt",
    ]
    proc, v = parse(builds, run, args, config=precision)
    assert proc.returncode == 0, proc.stderr
    eps = "0.100000001" if precision == "float" else "0.10000000000000001"
    assert (
        v["niter"] == ["-7"] and v["eps"] == [eps] and v["pos"] == ["-1", "-2.5", "300"]
    )
    assert v["flag"] == ["true"] and v["label"] == ["hi", "there"]
    assert v["limit"] == [
        "25",
        "nworkers",
        "3",
        "verbose",
        "1",
        "timing",
        "1",
        "print",
        "p.txt",
    ]
    assert v["output"] == ["out", "res.nrrd"]


def test_long_option_forms(builds, run):
    args = [
        *REQUIRED,
        "--limit",
        "7",
        "--nworkers",
        "2",
        "--verbose",
        "--timing",
        "--output",
        "x.nrrd",
    ]
    proc, v = parse(builds, run, args)
    assert proc.returncode == 0, proc.stderr
    assert v["limit"][:3] == ["7", "nworkers", "2"] and v["output"] == ["out", "x.nrrd"]


@pytest.mark.parametrize(
    "word,value",
    [
        ("true", "true"),
        ("1", "true"),
        ("yes", "true"),
        ("false", "false"),
        ("0", "false"),
        ("off", "false"),
    ],
)
def test_bool_words(builds, run, word, value):
    proc, v = parse(builds, run, ["-flag", word, *REQUIRED])
    assert proc.returncode == 0 and v["flag"] == [value]


def test_several_outputs(builds, run):
    proc, _ = parse(
        builds,
        run,
        [*REQUIRED, "-o-a", "fa.nrrd", "--output-b", "fb.nrrd"],
        variant="many",
    )
    assert proc.returncode == 0, proc.stderr
    outputs = [
        line.split()[1:]
        for line in proc.stdout.splitlines()
        if line.startswith("output ")
    ]
    assert outputs == [["a", "fa.nrrd"], ["b", "fb.nrrd"]]
    proc, _ = parse(builds, run, [*REQUIRED, "-o", "x.nrrd"], variant="many")
    assert error_line(proc) == "args_tool: unknown option '-o' (try -h)"


def test_help_of_shadowed_run_options_shows_long_form(builds, run):
    proc, _ = parse(builds, run, ["-h"], variant="shadow")
    assert proc.returncode == 10
    assert "  --nworkers N " in proc.stdout and "-n,--nworkers" not in proc.stdout
    assert "  --limit N " in proc.stdout and "-n <int>" in proc.stdout


def test_inputs_shadow_short_run_options(builds, run):
    proc, v = parse(
        builds,
        run,
        [*REQUIRED, "-n", "9", "-l", "4", "--nworkers", "3", "--limit", "8"],
        variant="shadow",
    )
    assert proc.returncode == 0, proc.stderr
    assert v["n"] == ["9"] and v["l"] == ["4"]
    assert v["limit"][:3] == ["8", "nworkers", "3"]


ERRORS = [
    ([], "args_tool: missing required inputs: -vol, -iso"),
    (["-vol", "v.nrrd"], "args_tool: missing required input: -iso"),
    (
        ["-vol", "v", "-iso", "abc"],
        "args_tool: bad value 'abc' for -iso (expected a finite real)",
    ),
    (
        ["-niter", "1.5", *REQUIRED],
        "args_tool: bad value '1.5' for -niter (expected int)",
    ),
    (
        ["-niter", "99999999999", *REQUIRED],
        "args_tool: bad value '99999999999' for -niter (expected int)",
    ),
    (
        ["-eps", "1e999", *REQUIRED],
        "args_tool: bad value '1e999' for -eps (expected a finite real)",
    ),
    (
        ["-flag", "maybe", *REQUIRED],
        "args_tool: bad value 'maybe' for -flag (expected bool)",
    ),
    (["-pos", "1", "2", *REQUIRED], "args_tool: option -pos expects 3 values, got 2"),
    (
        ["-pos", "1", "2", "3", "4", *REQUIRED],
        "args_tool: unexpected argument '4' (try -h)",
    ),
    ([*REQUIRED, "-bogus", "1"], "args_tool: unknown option '-bogus' (try -h)"),
    ([*REQUIRED, "-l"], "args_tool: option -l expects 1 value, got 0"),
    (
        [*REQUIRED, "-l", "-3"],
        "args_tool: bad value '-3' for -l (expected a step count >= 0)",
    ),
    (
        [*REQUIRED, "-n", "two"],
        "args_tool: bad value 'two' for -n (expected a worker count >= 0)",
    ),
    ([*REQUIRED, "-o"], "args_tool: option -o expects 1 value, got 0"),
]


@pytest.mark.parametrize(
    "args,message", ERRORS, ids=[m.split(": ", 1)[1][:40] for _, m in ERRORS]
)
def test_errors_are_one_line(builds, run, args, message):
    proc, _ = parse(builds, run, args)
    assert error_line(proc) == message


def test_long_int_inputs(builds, run):
    proc, v = parse(builds, run, ["-niter", "9000000000", *REQUIRED], config="long")
    assert proc.returncode == 0, proc.stderr
    assert v["niter"] == ["9000000000"]
