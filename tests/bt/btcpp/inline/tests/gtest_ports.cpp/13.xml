    <root BTCPP_format="4" >
      <BehaviorTree ID="Main">
        <ActionWithDefaultPort message="hello"/>
      </BehaviorTree>
    </root>
