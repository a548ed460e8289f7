"""The evaluation harness: task episodes, matches, tournaments, the report, benchmarks and soaks,
run over the builders of ``diagrams``."""
