"""The live web view of a landing (``vl land --web``, ``vl replay --serve``): a page, the
annotated camera as MJPEG and the state as JSON, served beside the loop (docs/land.md)."""
