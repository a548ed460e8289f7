"""Cache prerequisites shared by the 50 Hz systems."""


def untimed(system) -> set:
    """An output that depends on inputs, state and parameters, not on time.

    Python output ports depend on everything by default, time included, and a Simulator step sets
    the time: without this, a value computed for the command would be computed again by the
    periodic update in the same step.
    """
    return {system.all_input_ports_ticket(), system.all_state_ticket(), system.all_parameters_ticket()}


def declare_value_cache(system, description: str, initial, calc, prerequisites=None):
    """A cache entry holding a Python value (``initial``'s type), computed by ``calc(context)``.

    Drake's cache replaces output ports used only to share one computation between an output
    and an update: it is recomputed only when a prerequisite changes (default: ``untimed``).
    """
    from pydrake.common.value import AbstractValue
    from pydrake.systems.framework import ValueProducer

    def produce(context, value):
        value.set_value(calc(context))

    return system.DeclareCacheEntry(
        description,
        ValueProducer(allocate=lambda: AbstractValue.Make(initial), calc=produce),
        prerequisites if prerequisites is not None else untimed(system),
    )
