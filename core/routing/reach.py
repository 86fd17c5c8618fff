"""Which customers can be served at all, and why not the others.

A customer is served on its own route when one exists; if it cannot be served even alone (its
parcel outweighs the vehicle's payload, or no chain of charging detours gets there and back
within the battery limit), no route can serve it, so it is reported rather than searched for.
"""

from __future__ import annotations

from core.routing.charging import insert_stations
from core.routing.problem import RoutingProblem
from core.routing.solution import UnservedNode, UnservedReason


def split_servable(problem: RoutingProblem) -> tuple[list[int], list[UnservedNode]]:
    """Customers that some route can serve, and the others with their reasons."""
    servable: list[int] = []
    unserved: list[UnservedNode] = []
    for node in problem.customers:
        demand = float(problem.demand[node])
        if demand > problem.capacity:
            unserved.append(
                UnservedNode(
                    node,
                    UnservedReason.PAYLOAD_TOO_HEAVY,
                    f"parcel of {demand:g} exceeds the vehicle's capacity {problem.capacity:g}",
                )
            )
        elif insert_stations(problem, [node]) is None:
            unserved.append(
                UnservedNode(
                    node,
                    UnservedReason.UNREACHABLE,
                    "no route from the depot and back, even via charging stations, stays "
                    f"within the battery limit of {problem.energy_limit_wh:g} Wh",
                )
            )
        else:
            servable.append(node)
    return servable, unserved
