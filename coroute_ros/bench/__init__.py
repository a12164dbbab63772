"""`coroute bench`: seeded benchmark suites, a resumable runner, and the paper-style summary."""
