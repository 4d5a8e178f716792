"""The thesis longitudinal-wave rod (Er 2013, ch. 3.3/4.1) built from Python objects alone.

Run:  python docs/examples/thesis_rod.py
The same scene as scenarios/thesis_rod_longitudinal.toml; its errors are against the analytic
semi-infinite-rod solution, as the CLI reports them. Everything is SI (m, kg, s, Pa, N).
"""
import gdem_fracture as gf

E = 72.8e9  # Pa (the thesis input file)


def scene(t_end=4.0e-4, n_tets=1931):
    return gf.Simulation(
        name="thesis_rod_python",
        mesh=gf.rod(length=1.0, diameter=0.02, n_tets=n_tets),
        material=gf.Material(density=2789.0, young_modulus=E, poisson_ratio=0.33),
        # K = 100 E / (1 mm) = 7.28e15 N/m^3 (the thesis's "K = 100 x E" with its mm units: docs/units.md)
        bond=gf.Bond("linear_elastic", {"stiffness": {"multiple_of_E": 100.0, "per_length": 1.0e-3}}),
        loads=[gf.Traction(faces=gf.Box((-0.01, -0.01, 0.5), (0.01, 0.01, 0.51)), direction=(0.0, 0.0, -1.0),
                           time_function=gf.ThesisPulse(scale=1.0), name="end pulse")],
        time=gf.Time(end=t_end, output_interval=1.0e-6),
        output=gf.Output(sections=(0.5, 0.25, 0.0, -0.25, -0.5), plots=False, progress=False),
        reference=gf.Reference("semi_infinite_rod", loaded_end=0.5, section=0.0),
    )


def main(out=None):
    res = scene().run(out=out, progress=False)
    e = res.errors
    print(f"arrival time error {e['arrival_time_rel']:+.2%}, peak velocity error {e['peak_velocity_rel']:+.2%}, "
          f"L2 velocity error {e['l2_velocity_rel']:.2%}; wall time {res.summary['wall_time_s']:.1f} s")
    return res


if __name__ == "__main__":
    main()
