# A named camera viewpoint: it looks at the workspace centre from this azimuth and elevation (degrees) and
# distance (metres).
string name
float64 azimuth_deg
float64 elevation_deg
float64 distance
