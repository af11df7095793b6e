"""The benchmark's printed report: one table per section and the targets (the JSON's figures)."""

from __future__ import annotations

from typing import Any

from hybrid_pin.benchmarks.settings import FULL_SAMPLES

__all__ = ["format_report", "target_lines"]


def _fmt_stats(st: dict[str, float]) -> str:
    return f"{st['median']:10.2f} {st['min']:10.2f} {st['max']:10.2f}"


def _per_state_lines(ps: dict[str, Any] | None) -> list[str]:
    """Section 6: the per-state table and its targets (nothing when it did not run)."""
    if not ps:
        return []
    out = ["", f"6. per-state calls, {ps['robot']}, {ps['n_calls']} states ({ps['motion']}), "
               f"one call each, same pass; median over {ps['passes']} passes [us/call]",
           f"   {'call':<26}{'median':>9} {'p99':>9} {'x cD med':>9} {'p99 x cD':>9} "
           f"{'p99/med':>8}  p99/med of each pass"]
    for name, e in ps["calls"].items():
        each = " ".join(f"{x['p99'] / x['median']:.2f}" for x in e["passes"])
        out.append(f"   {name:<26}{e['median']:9.1f} {e['p99']:9.1f} "
                   f"{e['ratio_to_constraint_dynamics']:9.2f} "
                   f"{e['p99_ratio_to_constraint_dynamics']:9.2f} "
                   f"{e['p99_over_median']:8.2f}  {each}")
    worst = max(ps["max_rel_diff"].items(), key=lambda kv: kv[1])
    out.append(f"   largest rel diff: {worst[1]:.2e} ({worst[0]}); fallbacks to the robust "
               f"solver {ps['fallbacks']}; simulate residual {ps['simulate_max_residual']:.1e}")
    out.extend(target_lines(ps["targets"]))
    return out


def target_lines(targets: list[dict[str, Any]]) -> list[str]:
    """One ``[PASS]``/``[MISS]`` line per target: its statement, the measured figure, its unit."""
    return [f"   [{'PASS' if tg['pass'] else 'MISS'}] {tg['target']}: measured "
            f"{tg['measured']:.3g} {tg['unit']}" for tg in targets]


def _work_precision_lines(wp: dict[str, Any] | None) -> list[str]:
    """Section 7: error and wall per step of both simulators, the steps needed, the target."""
    if not wp:
        return []
    if "skipped" in wp:
        return ["", f"7. work-precision: skipped ({wp['skipped']})"]
    out = ["", f"7. work-precision: {wp['t_end_s']:g} s of the forging robot, end-state error "
               f"max |(u, du) - reference| (ours at dt {wp['reference_dt_s']:g} s); wall median "
               f"of {wp['rounds']} interleaved rounds",
           f"   MuJoCo at dt {wp['mujoco_reference_dt_s']:g} s vs that reference: "
           f"{wp['mujoco_ref_vs_ours']:.2e}",
           f"   {'simulator':<12}{'dt [s]':>10} {'steps':>7} {'error':>10} {'wall [ms]':>10}"]
    for name in ("hybrid_pin", "mujoco"):
        need = wp[name]["needed"]
        for r in wp[name]["rows"]:
            mark = "  <- needed" if need is not None and r["dt"] == need["dt"] else ""
            out.append(f"   {name:<12}{r['dt']:10.3g} {r['steps']:7d} {r['error']:10.2e} "
                       f"{r['wall_ms']:10.2f}{mark}")
    out.extend(target_lines(wp["targets"]))
    return out


def format_report(result: dict[str, Any]) -> str:
    """The printed tables."""
    out = []
    mi = result["machine"]
    out.append(f"machine: {mi['cpu']} ({mi['cores_available']} cores), python {mi['python']}, "
               f"numpy {mi['numpy']}, pinocchio {mi['pinocchio']}, BLAS {mi['blas_threads']}")
    idyn = result["inverse_dynamics"]
    out.append("")
    out.append(f"1. inverse dynamics, {idyn['robot']} (nq {idyn['nq']}, n {idyn['n_u']}, "
               f"{idyn['n_constraints']} closure rows), {idyn['n_samples']} samples, "
               f"{result['config']['repeats']} rounds [us/sample]")
    out.append(f"   symbolic model build: {idyn['symbolic_build_seconds']:.2f} s (not timed below)")
    out.append(f"   {'method':<22}{'median':>10} {'min':>10} {'max':>10} {'x hybrid':>9} "
               f"{'x floor':>9}")
    for name, e in idyn["methods"].items():
        out.append(f"   {name:<22}{_fmt_stats(e['us_per_sample'])} "
                   f"{e['ratio_to_hybrid_pin']:9.2f} {e['ratio_to_floor']:9.2f}")
    out.append(f"   hybrid_pin: {idyn['methods']['hybrid_pin']['note']}")
    for pair, v in idyn["max_rel_diff_tau"].items():
        out.append(f"   max rel diff tau_u {pair}: {v:.2e}")
    fd = result["forward_dynamics"]
    out.append("")
    out.append(f"2. forward dynamics, {fd['n_samples']} states [us/sample]")
    out.append(f"   {'method':<22}{'median':>10} {'min':>10} {'max':>10} {'x hybrid':>9}")
    for name, e in fd["methods"].items():
        out.append(f"   {name:<22}{_fmt_stats(e['us_per_sample'])} "
                   f"{e['ratio_to_hybrid_pin']:9.2f}")
    for pair, v in fd["max_rel_diff_ddu"].items():
        out.append(f"   max rel diff ddu {pair}: {v:.2e}")
    asm = result["assembly"]
    out.append("")
    out.append("3. assembly alone [us/sample]")
    out.append(f"   {'method':<22}{'median':>10} {'min':>10} {'max':>10} {'x warm':>9} "
               f"{'samples':>8}")
    for name, e in asm["methods"].items():
        out.append(f"   {name:<22}{_fmt_stats(e['us_per_sample'])} "
                   f"{e['ratio_to_warm_start']:9.2f} {e['n_samples']:8d}")
    out.append(f"   max |s_cold - s_warm|: {asm['max_abs_diff_s']:.2e}")
    sc = result["scaling"]
    out.append("")
    out.append(f"4. scaling, chain_arm(m), {sc['n_samples']} samples [us/sample, median]")
    out.append(f"   {'m':>4} {'nq':>4} {'hybrid_pin':>11} {'floor':>9} {'x floor':>8} "
               f"{'rel diff vs DAE':>16} {'residual':>9} {'cold s0 us':>11}")
    for r in sc["rows"]:
        out.append(f"   {r['m']:4d} {r['nq']:4d} {r['hybrid_pin_us']['median']:11.2f} "
                   f"{r['floor_us']['median']:9.2f} {r['ratio_to_floor']:8.2f} "
                   f"{r['max_rel_diff_tau_vs_full_dae']:16.2e} {r['max_residual']:9.1e} "
                   f"{r['cold_first_sample_us']:11.0f}")
    out.append(f"   fitted exponent: hybrid_pin {sc['exponent']:.3f}, floor "
               f"{sc['floor_exponent']:.3f}")
    out.append("")
    out.append("5. targets")
    cfg = result["config"]
    if cfg["samples"] < FULL_SAMPLES or cfg["robot"] != "forging":
        out.append(f"   (this run: {cfg['robot']}, {cfg['samples']} samples; the targets are stated "
                   f"for the forging robot over {FULL_SAMPLES} samples, where the cold assembly "
                   "of sample 0 is amortized: judge them on the full run)")
    out.extend(target_lines(result["targets"]))
    out.extend(_per_state_lines(result.get("per_state")))
    out.extend(_work_precision_lines(result.get("work_precision")))
    prof = result.get("profile")
    if prof:
        out.append("")
        out.append(f"   profile of hybrid_pin's batch ({prof['robot']}, {prof['n_samples']} "
                   f"samples, cProfile total {prof['total_us_per_sample']:.1f} us/sample "
                   "with profiler overhead), top by tottime:")
        out.append(f"   ({prof['note']})")
        out.append(f"   {'tottime us/sample':>18} {'share':>6} {'calls/sample':>12}  function")
        for r in prof["top_by_tottime"]:
            out.append(f"   {r['tottime_us_per_sample']:18.2f} {r['tottime_share']:6.1%} "
                       f"{r['ncalls_per_sample']:12.3g}  {r['function']}")
    return "\n".join(out)
