"""Reading runs, never running them: tables, statistics, figures, reports."""
