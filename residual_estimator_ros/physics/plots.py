"""Matplotlib views of a SimResult (Agg backend, for files)."""

from __future__ import annotations



def plot_sim(res, path: str, title: str = "") -> None:
    """Four panels: pressure, log p - log V, valve mass flows, temperatures."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    th = res.theta_deg
    fig, ax = plt.subplots(2, 2, figsize=(11, 7.5))
    ax[0, 0].plot(th, res.p_pa / 1e5)
    ax[0, 0].set(xlabel="crank angle, deg after firing TDC", ylabel="cylinder pressure, bar")
    ax[0, 1].loglog(res.v_m3 * 1e6, res.p_pa / 1e5)
    ax[0, 1].set(xlabel="volume, cm^3", ylabel="pressure, bar", title=f"polyC = {res.polyc:.4f}")
    ax[1, 0].plot(th, res.mdot_int_kg_s * 1e3, label="intake (+ into cylinder)")
    ax[1, 0].plot(th, res.mdot_exh_kg_s * 1e3, label="exhaust (+ into cylinder)")
    ax[1, 0].axvline(res.theta_ivc_deg, color="k", lw=0.6, ls=":")
    ax[1, 0].set(xlabel="crank angle, deg", ylabel="valve mass flow, g/s")
    ax[1, 0].legend(fontsize=8)
    ax[1, 1].plot(th, res.t_k, label="cylinder")
    ax[1, 1].plot(th, res.t_exh_port_k, label="exhaust imaginary pipe")
    ax[1, 1].axhline(res.t_exh_tc_k, color="r", ls="--", lw=0.8, label=f"thermocouple {res.t_exh_tc_k:.0f} K")
    ax[1, 1].set(xlabel="crank angle, deg", ylabel="temperature, K")
    ax[1, 1].legend(fontsize=8)
    for a in (ax[0, 0], ax[1, 0], ax[1, 1]):
        a.set_xlim(th[0], th[-1])
        a.grid(alpha=0.3)
    fig.suptitle(f"{title}  RGF {100 * res.rgf:.1f} %  airflow {1e3 * res.airflow_kg_s:.2f} g/s  "
                 f"IMEPn {res.imep_net_pa / 1e5:.2f} bar  cycles {res.cycles}"
                 + ("" if res.converged else "  NOT CONVERGED"))
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)

