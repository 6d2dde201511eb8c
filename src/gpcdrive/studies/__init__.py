"""Library work shared by the CLI, the report and the app: summaries, studies, boundaries."""
