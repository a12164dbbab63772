"""The planner's status (MissionCoordinator.status, the `status` topic) as one line for a terminal."""
from __future__ import annotations


def status_line(st: dict) -> str:
    """One line of the planner's status (what `coroute status` and the demo print)."""
    pm = st.get("predicted_mission_s")
    lat = st.get("last_replan_latency_s")
    parts = [f"t {st.get('t', 0) / 60:6.1f} min", f"rev {st.get('revision')}",
             f"predicted {pm / 60:.1f} min" if pm else "predicted -",
             f"visited {st.get('visited')}/{st.get('tasks')}", f"pending {st.get('pending_changes')}",
             f"team {len(st['team']['uavs'])}-{len(st['team']['ugvs'])}",
             f"replans {st.get('replans')}", f"last replan {lat * 1000:.0f} ms" if lat is not None else "",
             f"method {st.get('method_in_use') or st.get('method')}"]
    if st.get("fallback"):
        parts.append(f"fallback: {st['fallback']}")
    if st.get("last_refusal"):
        r = st["last_refusal"]
        parts.append(f"last refusal: {r['topic']}: {r['field']}: {r['reason']}")
    return " | ".join(p for p in parts if p)
