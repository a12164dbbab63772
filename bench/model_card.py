"""Write models/coroute_drl.md from the shipped model's metadata and an eval JSONL file (from bench/eval_drl.py).

Usage: python bench/model_card.py MODEL.pt EVAL.jsonl OUT.md [EXTRA_NOTE]
"""
import json, sys, torch, subprocess
model, evalfile, out = sys.argv[1], sys.argv[2], sys.argv[3]
extra = sys.argv[4] if len(sys.argv) > 4 else ""
p = torch.load(model, map_location="cpu", weights_only=False)
m = p["meta"]; tc = m.get("train_config") or {}
rows = [json.loads(l) for l in open(evalfile) if l.strip().startswith("{")]
nparams = sum(v.numel() for v in p["model"].values() if v.is_floating_point())
commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
last = m.get("curve_last") or {}
L = []
L.append("# coroute_drl.pt: the shipped DRL routing policy\n")
L.append("Encoder-decoder policy of Mondal et al. (section 4), trained with REINFORCE in this repository "
         "(`coroute_ros/learning/`). One model for all sizes and teams; loaded by `plan_drl` "
         "(methods `drl`, `drl-greedy`, `drl-mf`).\n")
L.append("## Architecture\n")
L.append(f"- config: `{json.dumps(p['config'])}`; {nparams:,} parameters; float32 weights.")
L.append("- encoder: linear embedding of (x, y, is_ground), 3 x (8-head MHA + BN + FF 512 + BN), d=128, padding masked.")
L.append("- UAV decoder: paper context (graph mean of Cat(h, visited) W_g + Cat(h_cur, fuel) W_c) plus the unvisited-node mean "
         "and the UAV clock; 8-head glimpse; single-head tanh-clipped (C=10) compatibility against separate visit / recharge keys.")
L.append("- UGV decoder: paper context from landing embeddings, landing times and the UGV clock (+ wait time).")
L.append("- dynamic biases (ours, zero-initialised): flight time, fuel after the leg, way home, UGV wait at landing points; "
         "UGV drive time and wait. " + ("Trained in this model." if any(k.startswith("node_bias") for k in p["model"]) else
         "Not present in this model (they load as zeros)."))
L.append("\n## Training\n")
L.append(f"- algorithm: REINFORCE, baseline `{tc.get('baseline')}` (POMO-style mean of K={tc.get('samples')} samples per instance), "
         f"Adam lr {tc.get('lr')} x{tc.get('lr_decay')} per epoch of {tc.get('epoch_steps')} steps, grad-norm clip {tc.get('grad_clip')}.")
L.append(f"- sizes (aerial:ground) {tc.get('sizes')} with weights {tc.get('size_weights')}; teams (UAVs:UGVs) {tc.get('teams')} "
         f"with weights {tc.get('team_weights')}; uniform task distribution; sortie agent selection, proximity assignment.")
L.append(f"- optimiser steps: {m.get('step')}; instances seen: {m.get('instances'):,} (each decoded {tc.get('samples')} times); "
         f"wall time of this run: {m.get('wall_s', 0) / 60:.1f} min. {extra}")
L.append("- hardware: 2 CPU cores shared with other work (2 DDP processes x 1 thread, gloo); no GPU.")
L.append(f"- code: git commit {m.get('git_commit')} at training start; card written at {commit}.")
if last:
    L.append(f"- last validation (greedy decoding, 16 fixed instances per config): mean ratio to greedy-construct {last.get('val_ratio')}.")
L.append("\n## Evaluation\n")
L.append("Mean mission time (min) over seeded instances (`generate(..., seed=1000+k)`; 20 per config for U15G5/U45G15, 5 for U60G20/U75G25), DRL(1024) = `plan_drl(inst, samples=1024)` (default auto assignment), rows marked greedy: `decode=\"greedy\"`; vs greedy-construct; "
         "every plan checked feasible by `simulate`. Seconds per instance (median) on the shared 2-core machine after training stopped (load ~1.1), 1 torch thread. Reproduce: `python bench/eval_drl.py --count 20 --samples 1024`.\n")
L.append("| config | DRL | greedy-construct | DRL / GC | paper DRL(10240) | DRL / paper | s / instance | fallbacks |")
L.append("|---|---|---|---|---|---|---|---|")
for r in rows:
    L.append(f"| {r['config']} | {r['drl']} | {r['greedy_construct']} | {r['ratio_gc']} | {r.get('paper_drl10240') or '-'} | "
             f"{r.get('ratio_paper') or '-'} | {r['sec_median']} | {r['fallbacks']} |")
L.append("")
L.append("Limitations: trained for minutes on CPU (the paper: 5.12M instances per model on a GPU); "
         "only the uniform distribution; paper numbers come from their own 100 test instances, ours from 10-20 seeded ones.")
open(out, "w").write("\n".join(L) + "\n")
print(open(out).read())
