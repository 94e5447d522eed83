"""cover-system: sim, controller and planner as one process with one executor, as a
component container would hold them. The controller and the sim still run their
periods on threads of their own; in between, they share nothing but DDS. The planner
plans in a worker process, so that its Python does not hold the controller's thread up
(the GIL: cover_planner.plan_worker)."""
from cover_planner.ros.controller_node import Controller
from cover_planner.ros.node_main import run
from cover_planner.ros.planner_node import Planner
from cover_sim.sim_node import Sim


def planner() -> Planner:
    """The planner, planning in a worker process."""
    return Planner(worker=True)


def main(args=None) -> None:
    run(Sim, args, Controller, planner)
