"""The dashboard's panels, one module each, each built from a :class:`app.lab.host.Host`."""
