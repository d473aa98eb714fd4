  <root BTCPP_format="4" >
    <BehaviorTree ID="Main">
      <Sequence>
        <CreateCatAsAnimal out_animal="{pet}" />
        <PrintCatName in_cat="{pet}" />
      </Sequence>
    </BehaviorTree>
  </root>
