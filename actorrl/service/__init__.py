"""The HTTP service: a coordinator that real agent processes join over an HTTP API."""
