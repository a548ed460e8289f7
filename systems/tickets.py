"""Cache prerequisites shared by the 50 Hz systems."""


def untimed(system) -> set:
    """An output that depends on inputs, state and parameters, not on time.

    Python output ports depend on everything by default, time included, and a Simulator step sets
    the time: without this, a value computed for the command would be computed again by the
    periodic update in the same step.
    """
    return {system.all_input_ports_ticket(), system.all_state_ticket(), system.all_parameters_ticket()}
