"""The simulation layer: the loop description, the diagram, the compiled loop,
scenarios, event-exact simulation and the paper's metrics."""
