"""The asyncio actor runtime: agent actors, the coordinator, clocks, messages, transports."""
