"""The studio: a live preview of normal-map generation in the browser (``normalkit studio``)."""
