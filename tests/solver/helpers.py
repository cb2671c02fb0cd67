"""Small hand-made models with closed-form answers, shared by the solver tests."""
import numpy as np

from solver.model import GafTable, ModalModel, NonlinearElement, OutputRow


def oscillator(mass=2.0, k_free=0.0, k_hinge=50.0, c=0.0, freeplay=0.01, kind="bush", backups=(np.inf, np.inf),
               n_k=6):
    """1-DOF rotational oscillator δ = ξ with zero aerodynamics."""
    row = np.array([1.0])
    if kind == "bush":
        el = NonlinearElement("hinge", "bush", k_hinge, freeplay, k_hinge * np.outer(row, row), row)
    else:
        el = NonlinearElement("hinge", "actuator", k_hinge, freeplay, k_hinge * np.outer(row, row), row,
                              backup_main=backups[0], backup_cs=backups[1])
    gaf = GafTable(mach=[0.0], k=np.linspace(0, 1, n_k), q=np.zeros((1, n_k, 1, 1)), ref_chord_m=1.0)
    return ModalModel("osc", ["theta"], [[mass]], [[c]], [[k_free]], [el], gaf,
                      outputs=[OutputRow("theta", row, 0, "rad"), OutputRow("theta_acc", row, 2, "rad/s^2")])
