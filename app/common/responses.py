"""Response helpers: GeoJSON media type."""

from __future__ import annotations

from fastapi.responses import JSONResponse

GEOJSON_MEDIA_TYPE = "application/geo+json"


class GeoJSONResponse(JSONResponse):
    media_type = GEOJSON_MEDIA_TYPE
