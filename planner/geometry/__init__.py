"""Geometry helpers: planar poses (:mod:`.planar`), Dubins paths (:mod:`.dubins`), the faces of
the object and the tumbles between them (:mod:`.faces`)."""
