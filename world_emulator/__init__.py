"""The simulated world: target motion and obstacles (pure model, :mod:`world`) and the
process that publishes them over zenoh (:mod:`process`). Imports :mod:`protocol` only."""
