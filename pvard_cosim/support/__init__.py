"""What every layer may use and that knows nothing of drilling: files written whole
(:mod:`.files`), progress on a terminal (:mod:`.progress`), zip archives read safely and written
reproducibly (:mod:`.archives`)."""
