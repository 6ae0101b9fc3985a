"""Programs for robot controllers: KUKA KRL (:mod:`.krl`), E6POS with Status/Turn out and back in."""
