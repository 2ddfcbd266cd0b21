name: bad_yaml_syntax
frame:
  lat0_deg: 33.0
 lon0_deg: -117.0
