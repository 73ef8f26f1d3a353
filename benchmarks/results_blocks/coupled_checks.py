"""The coupled runs' blocks of docs/results.md ("Coupled runs"): the coupled laminar scene's
checks (``coupled_checks.json``), the coupler killed at random moments and restarted
(``kill_restart.json``), the malformed frames against each receiver (``fuzz_exchange.json``);
each block reads its one record."""

from __future__ import annotations

from results_blocks.common import short, written_by

#: the restart check's compared datasets, as the record names them
RESTART_DATASETS = ("surface_displacement", "windows/force")
#: the fuzz's receivers, in the table's order, as the record names them and as the row does
FUZZ_ENDS = {"coupler": "coupler channel", "echo": "ibmExchangeEcho", "solid": "solid server",
             "fluid": "pimpleFoam + option"}
#: the fuzz's outcomes that end a receiver cleanly: its exit with one message (``ended``), or
#: at the coupler's end a ProtocolError on a closed connection or a timeout
FUZZ_ENDED = ("ended", "closed", "timeout")


def _table(rows: list[tuple[str, str]]) -> str:
    return "\n".join(["| check | result |", "|---|---|"]
                     + [f"| {check} | {result} |" for check, result in rows])


def _percent(x: float) -> str:
    """A signed relative difference in per cent, one decimal: +7.3 %, -1.8 %."""
    return f"{100 * x:+.1f} %"


def _static_row(c: dict) -> tuple[str, str]:
    """The continuum calibration against its requirement, then the lattice calibration's runs."""
    continuum, *lattice = c["runs"]
    markers = {1: "surface markers", 0: "every particle a marker"}
    others = ", ".join(f"{_percent(r['relative_off'])} with {markers[r['marker_layers']]}"
                       for r in lattice)
    drift = max(r["change_over_last_20_windows"] for r in c["runs"])
    return ("static top displacement vs tau_w h_p / G (tau_w from the force on the plate)",
            (f"{_percent(continuum['relative_off'])} with the thesis's continuum calibration, m = 2, "
            f"surface markers (requirement {continuum['requirement'] * 100:g} %: "
            f"{'met' if continuum['met'] else 'NOT MET'}); the lattice calibration (its lattice "
            f"shear modulus {lattice[0]['c44_over_g']:.3f} G) {others}; each unchanged to "
            f"{short(drift)} over its last 20 windows"))


def _balance_row(c: dict) -> tuple[str, str]:
    return ("total load on the solid vs total force of the fluid on the plate, every window",
            (f"round-off over {c['windows']} windows: {short(c['tangential_off_over_largest'])} "
            f"of the largest force (x, y), the net normal load {short(c['normal_over_largest'])} "
            f"(the plate-mean normal load removed); requirement {short(c['requirement'])}: "
            f"{'met' if c['met'] else 'NOT MET'}"))


def _similar_row(c: dict) -> tuple[str, str]:
    f = c["factor"]
    req = c["requirement"]
    return ((f"two similar scenes (U0 x {f:g}, E and G0 x {f * f:g}, c x {f:g}), {c['windows']} "
            "windows"),
            (f"the same non-dimensional history: forces to {short(c['force_off_over_largest'])} "
            f"and surface displacements to {short(c['displacement_off_over_largest'])} of their "
            f"largest (requirement {short(req['force'])}), window times to "
            f"{short(c['time_relative_off'])} (requirement {short(req['time'])}): "
            f"{'met' if c['met'] else 'NOT MET'}"))


def _restart_row(c: dict) -> tuple[str, str]:
    cases = c["cases"]

    def same(case: dict) -> bool:
        return (all(case[d]["bit_for_bit"] for d in RESTART_DATASETS) and case["windows"]
                and case["moved_after_checkpoint"] and case.get("solid_state_bit_for_bit", True))

    def label(case: dict) -> str:
        return case["case"] + (" and its solid checkpoint state"
                               if "solid_state_bit_for_bit" in case else "")

    alike = [label(case) for case in cases if same(case)]
    differ = [label(case) for case in cases if not same(case)]
    result = (f"the same run bit for bit, before the checkpoint and after it, in {len(alike)} "
              f"of {len(cases)} cases: {', '.join(alike) or 'none'}")
    if differ:
        result += f"; DIFFERS: {', '.join(differ)}"
    checkpoint = ", ".join(map(str, sorted({case["checkpoint"] for case in cases})))
    return (("restart from a checkpoint vs an uninterrupted run (20 windows, restarted from "
             f"window {checkpoint}; `tests/coupling/test_coupled.py`, "
             "`tests/coupling/test_coupled_nonmatching.py`)"), result)


def _wall_row(c: dict) -> tuple[str, str]:
    steps = ", ".join(map(str, c["steps_per_window"]))
    parts = ", ".join(f"{part} {c[part + '_s']:.1f} s"
                      for part in ("fluid", "solid", "exchange", "coupler"))
    return (f"wall-time split (`{c['command']}`, {c['windows']} windows of {steps} steps)",
            f"{parts}; the command {c['command_s']:.1f} s")


def coupled_checks(data: dict) -> str:
    """The coupled laminar scene's checks (``coupled_checks.json``, ``checks``)."""
    c = data["checks"]
    rows = [_static_row(c["static_top_displacement"]), _balance_row(c["load_balance"]),
            _similar_row(c["similar_histories"]), _restart_row(c["restart"]),
            _wall_row(c["wall_time_split"])]
    return f"{_table(rows)}\n\n{written_by(data['command'])}"


def kill_restart(data: dict) -> str:
    """The coupler SIGKILLed at random moments, then restarted (``kill_restart.json``)."""
    delays = [r["delay_s"] for r in data["results"]]
    checkpoints = sorted({r["checkpoint"] for r in data["results"]})
    outcomes = ", ".join(f"{n} of {data['trials']} {outcome}"
                         for outcome, n in data["outcomes"].items())
    check = (f"the turbulent reduced scene ({data['scene']}) with its coupler SIGKILLed "
             f"{min(delays):.3f}-{max(delays):.2f} s after its window-"
             f"{', '.join(map(str, checkpoints))} checkpoint, the solvers killed, then "
             f"`--restart` for {data['restart_windows']} windows ({data['trials']} trials, "
             f"{data['wall_s'] / 60:.1f} min)")
    result = (f"{outcomes} (\"same run\": the {data['restart_windows']} windows after the "
              "restart equal the uninterrupted run's history to the last bit: "
              f"{', '.join(data['compared'])})")
    return f"{_table([(check, result)])}\n\n{written_by(data['command'])}"


def fuzz_exchange(data: dict) -> str:
    """Malformed frames against each receiver (``fuzz_exchange.json``, ``ends``)."""
    ends = data["ends"]
    frames = sum(end["frames"] for end in ends.values())
    each = ", ".join(f"{FUZZ_ENDS[name]} {ends[name]['frames']}" for name in FUZZ_ENDS)
    outcomes: dict[str, int] = {}
    for end in ends.values():
        for outcome, n in end["outcomes"].items():
            outcomes[outcome] = outcomes.get(outcome, 0) + n
    failures = sum(end["failures"] for end in ends.values())
    wall = sum(end["wall_s"] for end in ends.values())
    check = (f"malformed frames against each receiver (seed {data['seed']}, "
             f"{wall / 60:.1f} min)")
    ended = sum(outcomes.get(outcome, 0) for outcome in FUZZ_ENDED)
    result = (f"{frames} frames: {each}; {outcomes.get('accepted', 0)} accepted (still valid), "
              f"{outcomes.get('refused', 0)} refused with one message, {ended} ended cleanly "
              "(the receiver's exit with one message, or the coupler's error naming the peer "
              f"and the frame); {failures} failures (crash, unclear or hang)")
    return f"{_table([(check, result)])}\n\n{written_by(data['command'])}"
