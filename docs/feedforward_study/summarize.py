"""Print the robustness summary tables (markdown) of results_robust_*.json."""
import json, sys, numpy as np
for f in sys.argv[1:]:
    r = json.load(open(f)); print(f"\n{f}\n\n| plant | FF nominal RMS/max | FF all ×0.8 | FF all ×1.2 | FF random ±20 % (8 seeds): RMS mean ± sd [min, max]; worst max |\n|---|---|---|---|---|")
    for pl in dict.fromkeys(x["plant"] for x in r):
        xs = [x for x in r if x["plant"] == pl]
        g = {x["ff"]: x for x in xs}
        rnd = [x for x in xs if "random" in x["ff"]]; rr = [x["rms"] for x in rnd]
        c = lambda x: f"{x['rms']:.3f} / {x['max']:.3f}"  # noqa: E731
        print(f"| {pl} | {c(g['FF nominal'])} | {c(g['FF all x0.8'])} | {c(g['FF all x1.2'])} | {np.mean(rr):.3f} ± {np.std(rr):.3f} [{min(rr):.3f}, {max(rr):.3f}]; {max(x['max'] for x in rnd):.3f} |")
