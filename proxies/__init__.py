"""zenstage proxies."""
