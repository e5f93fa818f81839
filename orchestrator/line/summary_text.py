"""Text tables of the overhead-line layer: EN 50317 statistics beside the EN 50318:2002 ranges,
the summary printed at the end of ``ocsim run``."""

from __future__ import annotations

from typing import Optional

from .en50318 import check_en50318

__all__ = ["SUMMARY_ROWS", "format_statistics", "format_summary", "format_timing", "format_value"]


#: rows of the summary table: key, label, unit, format
SUMMARY_ROWS = (
    ("mean", "mean contact force Fm", "N", "{:.2f}"),
    ("std", "standard deviation σ", "N", "{:.2f}"),
    ("stat_max", "statistical max Fm + 3σ", "N", "{:.2f}"),
    ("stat_min", "statistical min Fm − 3σ", "N", "{:.2f}"),
    ("max", "real max", "N", "{:.2f}"),
    ("min", "real min", "N", "{:.2f}"),
    ("uplift_max_mm", "max uplift at support", "mm", "{:.2f}"),
    ("contact_loss_percent", "loss of contact", "%", "{:.2f}"),
)


def format_value(value, fmt="{:.2f}") -> str:
    return "—" if value is None else fmt.format(value)


def format_statistics(stats: dict, speed_kmh: Optional[int] = None) -> str:
    """The EN 50317 statistics of one pantograph as a text table; with ``speed_kmh`` (250 or
    300) the EN 50318:2002 reference ranges and in/out beside them."""
    if "error" in stats:
        return f"  statistics not available: {stats['error']}"
    ranges = {r["quantity"]: r for r in check_en50318(stats, speed_kmh)} if speed_kmh else {}
    head = f"  {'quantity':28s} {'unit':>4s} {'ocsim':>9s}"
    if ranges:
        head += f" {'EN 50318 ' + str(speed_kmh) + ' km/h':>20s}  in/out"
    lines = [head]
    for key, label, unit, fmt in SUMMARY_ROWS:
        line = f"  {label:28s} {unit:>4s} {format_value(stats.get(key), fmt):>9s}"
        if key in ranges:
            r = ranges[key]
            rng = f"{r['low']:g}" if r["low"] == r["high"] else f"{r['low']:g} – {r['high']:g}"
            line += f" {rng:>20s}  {'in' if r['inside'] else 'OUT'}"
        lines.append(line)
    if ranges:
        n_in = sum(r["inside"] for r in ranges.values())
        lines.append(f"  {n_in} of {len(ranges)} quantities inside the EN 50318:2002 ranges")
    return "\n".join(lines)


def format_summary(summary: dict, post: Optional[dict] = None) -> str:
    """The summary table printed at the end of ``ocsim run``."""
    post = post or {}
    lines = []
    spans = None
    for name, stats in summary.get("pantographs", {}).items():
        spans = stats.get("spans_evaluated", spans)
        lines.append(f"{name}: contact force filtered 0–20 Hz over spans {spans}")
        lines.append(format_statistics(stats, post.get("en50318_speed")))
    b = summary.get("displacement_indices")
    if b:
        where = "exact mid-span" if b.get("exact_midspan") else "nearest monitor point"
        x = f" at X = {b['x']:.1f} m" if b.get("x") is not None else ""
        lines.append(f"seed eq. 16 indices, contact wire {b.get('signal', '')}{x} ({where}): "
                     f"b_p = {b['b_p']:.4g} m·s, b_v = {b['b_v']:.4g} m·s, b_g = {b['b_g']:.4g} m·s")
    arm = summary.get("steady_arm_compression")
    if arm:
        lines.append("steady arms: " + (
            f"COMPRESSED (a hinged arm cannot carry it): up to {arm['max_arms']} arm(s), first "
            f"at t = {arm['first_time_s']:.4g} s, {arm['share_of_time']:.1%} of the samples"
            if arm["flag"] else "always in tension"))
    timing = format_timing(summary)
    if timing:
        lines.append(timing)
    return "\n".join(lines)


def format_timing(summary: dict) -> str:
    """"simulated … s in … s wall: start-up …, stepping …" of a summary ("" without times):
    the cost of a run is the stepping's; the start-up (FMU loading, initialisation: the
    catenary's form-finding, and its kernel's compile the first time on a machine) apart."""
    sim, wall = summary.get("sim_time_s"), summary.get("wall_time_s")
    stepping, startup = summary.get("stepping_wall_s"), summary.get("startup_wall_s")
    if wall is not None and sim and stepping is not None:
        return (f"simulated {sim:.4g} s in {wall:.1f} s wall: start-up "
                f"{startup if startup is not None else wall - stepping:.1f} s (FMUs loaded "
                f"and initialised), stepping {stepping:.1f} s "
                f"({stepping / sim:.2f} s wall per simulated s)")
    if wall is not None and sim:    # a summary of before the start-up was recorded apart
        return (f"simulated {sim:.4g} s in {wall:.1f} s wall "
                f"({wall / sim:.2f} s wall per simulated s)")
    return ""
