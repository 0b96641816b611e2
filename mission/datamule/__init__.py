"""Data-mule mission, Chapter 4: optical tracking and pointing (Sec. 4.2) and the sensor
search and upload (Sec. 4.3). docs/datamule.md has the models, decisions and figures."""
