"""API keys, roles and tenants: who may call the service, and whose resources they see."""
