"""viz/mission_figure.py, the demo's picture: one panel per plan revision and the executed mission,
drawn with the same roads as a plan's figure (viz/routes_plot.py)."""
from coroute_ros.methods.registry import plan
from coroute_ros.problem.generator import generate
from coroute_ros.simulation.simulator import simulate
from coroute_ros.viz.mission_figure import mission_figure


def test_a_panel_per_revision_and_one_for_the_executed_mission(tmp_path):
    inst = generate(8, 4, 2, 1, seed=2)
    p = plan(inst, "greedy-construct")
    res = simulate(inst, p)
    p.timings = {name: [{"arrive_s": t.arrive_s, "start_s": t.start_s, "end_s": t.end_s} for t in tl]
                 for name, tl in res.timelines.items()}
    revisions = [{"number": n, "effective_s": at, "instance": inst, "plan": p, "new_tasks": (),
                  "mission_time_s": res.mission_time_s} for n, at in ((1, 0.0), (2, 600.0))]
    out = tmp_path / "mission.png"
    mission_figure(revisions, (inst, p), out)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 20000
