"""DBSPlan."""
