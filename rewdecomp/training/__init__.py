"""Infrastructure shared by every algorithm: checkpoints, logging, evaluation, seeding."""
