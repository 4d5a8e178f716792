"""A notched bar pulled apart until it breaks, built from arrays of points and tets.

Run:  python docs/examples/notched_bar.py
A 1 x 1 x 10 cm aluminium bar of 5 mm cells with half its section cut away over the middle
layer; both ends pulled at 0.1 m/s (smooth ramp over 20 us). Bilinear bonds (20 MPa, G_c =
50 J/m^2) fail where their damage reaches 1, the bar separates at the notch, and the energy
ledger stays closed. Everything is SI.
"""
import numpy as np

import gdem_fracture as gf
from gdem_fracture.mesh.box import structured_box

E = 72.8e9
H = 0.005  # cell size, m


def bar_arrays():
    box = structured_box((2, 2, 20), (0.01, 0.01, 0.1))
    c = box.points[box.tets].mean(axis=1)
    notch = (c[:, 2] > 0.045) & (c[:, 2] < 0.055) & (c[:, 0] < 0.005)
    return box.points, box.tets[~notch]


def scene(t_end=1.2e-4):
    ends = [gf.Plane((0.0, 0.0, z), (0.0, 0.0, 1.0), 1e-9) for z in (0.0, 0.1)]
    return gf.Simulation(
        name="notched_bar",
        mesh=bar_arrays(),
        material=gf.Material(density=2789.0, young_modulus=E, poisson_ratio=0.33),
        bond=gf.Bond("bilinear", dict(stiffness=100 * E / H, strength_normal=20e6, strength_shear=20e6,
                                      G_Ic=50.0, G_IIc=50.0, bk_eta=2.0)),
        loads=[gf.Velocity(nodes=end, direction=(0.0, 0.0, sign), time_function=gf.SmoothRamp(0.1, 2e-5),
                           components=(2,), name=name)
               for end, sign, name in ((ends[0], -1.0, "bottom"), (ends[1], 1.0, "top"))],
        time=gf.Time(end=t_end, output_interval=1e-6),
        output=gf.Output(gauges=(gf.Gauge("elongation", nodes=ends[1], minus=ends[0], direction=(0.0, 0.0, 1.0)),),
                         plots=False, progress=False),
    )


def main(out=None):
    res = scene().run(out=out, progress=False)
    s = res.summary
    force = np.abs(res.reaction("top")[:, 2])
    print(f"{s['n_bonds_deleted']} bonds deleted; peak force {force.max():.1f} N, final {force[-1]:.2f} N; "
          f"dissipated {res.series['dissipated'][-1] * 1e3:.3f} mJ; energy balance error "
          f"{s['energy_balance_error']:.1e}; wall time {s['wall_time_s']:.1f} s")
    return res


if __name__ == "__main__":
    main()
