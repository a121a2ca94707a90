"""Check: the Python loop (harness.run) reproduces the fw-host SIL runs of the baseline."""
import time, numpy as np, harness as H
for kind in ("circle", "square"):
    qt, meta, hl = H.load_ref(kind)
    ctrl = H.make_ctrl(H.table_params())
    t0 = time.time(); log, _ = H.run(ctrl, qt, meta); dt = time.time() - t0
    m_py, m_hil = H.measure(log, meta), H.measure(hl, meta)
    dq = np.nanmax(np.abs(log["q"] - hl["q"])); du = np.nanmax(np.abs(log["duty_applied"] - hl["duty_applied"]))
    keys = ["cart_rms_mm", "cart_max_mm", "effort_rms"] if kind == "circle" else ["overshoot_pct", "settling_s", "final_err_rad", "effort_rms"]
    print(kind, f"{dt:.1f}s", "max|dq|", dq, "max|dduty|", du)
    for k in keys: print("  ", k, "python", m_py[k], "fw-host", m_hil[k])
