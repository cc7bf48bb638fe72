"""The joints' estimator: settings table, estimator registry, the per-message estimator."""
