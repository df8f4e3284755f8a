"""Run reports: chart series aggregated for the pages, and exports (HTML, Markdown, JSON, PDF)."""
