mission:
  name: café
