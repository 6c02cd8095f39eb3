"""bendbench: a solver benchmark for sketch cross fields."""
