"""FastAPI app: JSON API, Server-Sent Events and the server-rendered pages."""
