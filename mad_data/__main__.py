from mad_data.cli import main

main()
