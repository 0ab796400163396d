"""The web page and its JSON API (``steerable serve``; the ``web`` extra: FastAPI and uvicorn)."""
