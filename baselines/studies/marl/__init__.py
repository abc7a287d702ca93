"""The multi-agent study: k learners per team, algorithms, ad-hoc teammates."""
