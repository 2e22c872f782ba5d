"""The ``solonav`` command."""
