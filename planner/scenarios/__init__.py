"""Scenario files: push scenarios (:mod:`.push`) and multi-mode scenarios (:mod:`.modes`)."""
