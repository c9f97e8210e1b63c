"""Geometry helpers: planar poses (:mod:`.planar`), Dubins paths (:mod:`.dubins`), the bottom edges
the object tumbles and pivots about (:mod:`.edges`), the faces of the object and the tumbles
between them (:mod:`.faces`)."""
