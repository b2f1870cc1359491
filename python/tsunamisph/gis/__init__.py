"""GIS input: DEM and building readers, CRS choice, region clipping (stage ``gis``)."""
