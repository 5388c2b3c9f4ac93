"""The shipped scenario files (``*.toml``): see mission.scenario.list_scenarios()."""
