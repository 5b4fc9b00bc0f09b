"""The API's routers, one resource each; all mounted under ``/api/v1``."""
